stun_add_test(eval metrics SOURCES metrics_test.cpp LINKS stun_eval)
stun_add_test(eval knn SOURCES knn_test.cpp LINKS stun_eval)
stun_add_test(eval histogram_spread SOURCES histogram_spread_test.cpp LINKS stun_eval opencv_imgcodecs)
stun_add_test(eval reference_parity SOURCES reference_parity_test.cpp LINKS stun_eval)
