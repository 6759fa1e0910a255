stun_add_test(app cli SOURCES cli_test.cpp LINKS stun_jobs stun_io)
add_dependencies(test_app_cli stun)
stun_add_test(app experiment SOURCES experiment_cli_test.cpp LINKS stun_io)
add_dependencies(test_app_experiment stun)
# The derived uncertainties and decision metrics against an independent numpy
# implementation of evaluation.md (tests/python/derived_reference.py).
add_test(NAME app/derived_reference
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/python/derived_reference.py
                 $<TARGET_FILE:stun>)
set_tests_properties(app/derived_reference PROPERTIES TIMEOUT 300)
