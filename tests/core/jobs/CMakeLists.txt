stun_add_test(jobs tables SOURCES tables_test.cpp LINKS stun_train_jobs stun_jobs stun_eval)
