stun_add_test(app cli SOURCES cli_test.cpp LINKS stun_jobs stun_io)
add_dependencies(test_app_cli stun)
stun_add_test(app experiment SOURCES experiment_cli_test.cpp LINKS stun_io)
add_dependencies(test_app_experiment stun)
