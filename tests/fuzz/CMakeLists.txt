# The fuzzing suite (tests/fuzz/fuzz.py and faults.py). CI runs a short,
# fixed-seed subset; `fuzz.py --iterations N` is the long mode for a person.
add_executable(fuzz_mat73 fuzz_mat73.cpp)
target_link_libraries(fuzz_mat73 PRIVATE stun_io opencv_imgcodecs)
target_include_directories(fuzz_mat73 PRIVATE ${PROJECT_SOURCE_DIR})

add_test(NAME fuzz/readers
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/fuzz.py --stun $<TARGET_FILE:stun>
                 --helper $<TARGET_FILE:fuzz_mat73> --work ${CMAKE_CURRENT_BINARY_DIR}/readers
                 --iterations 8 --seed 1 --jobs 2)
set_tests_properties(fuzz/readers PROPERTIES TIMEOUT 1200)

# kill -9, SIGTERM and SIGHUP at seeded moments and a full disk (RLIMIT_FSIZE) for every long
# command, on the seeds fuzz/readers makes.
add_test(NAME fuzz/faults
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/faults.py --stun $<TARGET_FILE:stun>
                 --work ${CMAKE_CURRENT_BINARY_DIR}/readers --kills 2 --disk-rounds 2 --seed 1)
set_tests_properties(fuzz/readers PROPERTIES FIXTURES_SETUP fuzz_seeds)
set_tests_properties(fuzz/faults PROPERTIES FIXTURES_REQUIRED fuzz_seeds TIMEOUT 1200)

# Every control character in the names of a run file (method, dataset, split, images,
# attributes): info, eval, export, report and gui show them escaped in every format.
add_test(NAME fuzz/hostile_strings
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/hostile_strings.py
                 --stun $<TARGET_FILE:stun> --work ${CMAKE_CURRENT_BINARY_DIR}/readers)
set_tests_properties(fuzz/hostile_strings PROPERTIES FIXTURES_REQUIRED fuzz_seeds TIMEOUT 600)

# Option cases generated from every command's option definitions (NaN, hex, junk, out of
# range, unknown choices, options given in vain), checked in one batch by stun-full.
add_test(NAME fuzz/options
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/option_cases.py
                 --stun-full $<TARGET_FILE:stun-full>)
set_tests_properties(fuzz/options PROPERTIES TIMEOUT 300)
