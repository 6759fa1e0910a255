stun_add_test(jobs tables SOURCES tables_test.cpp LINKS stun_train_jobs stun_jobs stun_eval)
stun_add_test(jobs derived_methods SOURCES derived_methods_test.cpp LINKS stun_jobs stun_io stun_eval)
stun_add_test(jobs stun_pickle SOURCES stun_pickle_test.cpp LINKS stun_jobs stun_io stun_eval stun_torchio stun_test_support)
stun_add_test(jobs pooled_run SOURCES pooled_run_test.cpp LINKS stun_jobs stun_io stun_eval)
