stun_add_test(app cli SOURCES cli_test.cpp LINKS stun_jobs stun_io)
add_dependencies(test_app_cli stun)
stun_add_test(app experiment SOURCES experiment_cli_test.cpp LINKS stun_io)
add_dependencies(test_app_experiment stun)
# The derived uncertainties and decision metrics against an independent numpy
# implementation of docs/metrics.md "Derived uncertainties" and "Top-1 decision
# metrics" (tests/python/derived_reference.py).
add_test(NAME app/derived_reference
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/python/derived_reference.py
                 $<TARGET_FILE:stun>)
set_tests_properties(app/derived_reference PROPERTIES TIMEOUT 300)
# Every command line README.md and docs/ show parses (required options,
# choices, ranges, no unknown option), checked by the program itself with
# STUN_CHECK_COMMAND_LINE=1; and the extraction's own self-test.
file(GLOB_RECURSE STUN_DOCS_MD CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/docs/*.md)
add_test(NAME app/readme_commands
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/app/readme_commands.py
                 $<TARGET_FILE:stun-full> ${PROJECT_SOURCE_DIR}/README.md ${STUN_DOCS_MD})
add_test(NAME app/readme_commands_self_test
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/app/readme_commands.py --self-test)
set_tests_properties(app/readme_commands PROPERTIES TIMEOUT 300)
# The docs stand on their own: every link, image and #anchor of README.md,
# CHANGELOG.md and docs/ exists, nothing in the sources or the docs points
# outside the repository, README.md stays short; and the HTML user guide
# built from them (docs-site) holds every page and image.
add_test(NAME app/docs_links
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/app/docs_links.py
                 ${PROJECT_SOURCE_DIR} --site ${PROJECT_BINARY_DIR}/docs/html)
add_test(NAME app/docs_links_self_test
         COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/app/docs_links.py --self-test)

# A folder owns its set of output files: no stale file of an earlier export,
# report or screenshot stays; another command's output is refused unless --force.
add_test(NAME app/output_sets
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/output_sets.py
                 --stun $<TARGET_FILE:stun> --work ${PROJECT_BINARY_DIR}/tests/fuzz/readers)
set_tests_properties(app/output_sets PROPERTIES FIXTURES_REQUIRED fuzz_seeds TIMEOUT 600)

# stun decide on the fuzz seeds: both rules' numbers, seeded halvings of one run, and the
# calibration runs it must refuse.
add_test(NAME app/decide
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/decide.py --stun $<TARGET_FILE:stun>
                 --stun-full $<TARGET_FILE:stun-full> --work ${PROJECT_BINARY_DIR}/tests/fuzz/readers)
set_tests_properties(app/decide PROPERTIES FIXTURES_REQUIRED fuzz_seeds TIMEOUT 600)

# Golden metrics: the tiny demo from an empty folder must reproduce every
# trained number of tests/golden/demo_tiny.json (refreshed on purpose with
# --update, in the commit that moves them); and the comparison's self-test.
add_test(NAME app/demo_golden
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/demo_golden.py
                 --stun $<TARGET_FILE:stun>)
set_tests_properties(app/demo_golden PROPERTIES TIMEOUT 900)
add_test(NAME app/demo_golden_self_test
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/demo_golden.py --self-test)

# Data-parallel training and embedding on c10d over loopback: two ranks
# against one process step by step (teacher, student, BTL), a distributed
# embedding's run file against one process's, a killed rank, bad
# configurations (docs/commands/distributed.md).
add_test(NAME app/distributed
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/distributed.py
                 --stun $<TARGET_FILE:stun> --work ${PROJECT_BINARY_DIR}/tests/distributed)
set_tests_properties(app/distributed PROPERTIES TIMEOUT 900 RUN_SERIAL TRUE)
