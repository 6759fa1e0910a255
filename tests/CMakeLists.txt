# Tests mirror core/, ui/ and app/. Each is a QtTest executable registered as
# "<folder>/<name>" (cmake/StunHelpers.cmake).

add_subdirectory(support)
add_subdirectory(core/eval)
add_subdirectory(core/io)
add_subdirectory(core/synth)
add_subdirectory(ui)
add_subdirectory(app)
add_subdirectory(core/model)
add_subdirectory(core/torchio)
add_subdirectory(core/train)
add_subdirectory(core/jobs)
add_subdirectory(core/util)
add_subdirectory(core/verify)
add_subdirectory(fuzz)

# The file readers' tests (every damaged-file case) and the process isolation
# they rely on, labelled "readers": README command (2) builds them a second
# time with AddressSanitizer and UBSan (-DSTUN_SANITIZE=ON) and runs them
# with `ctest -L readers`.
add_custom_target(readers
  DEPENDS test_io_npy test_io_structure_file test_io_folder_layout test_io_run_file
          test_io_run_file_stream
          test_io_dataset_folder test_io_msls test_torchio_torch_file test_util_util)
if(TARGET sanitizer_canary)
  add_dependencies(readers sanitizer_canary)
endif()

# The install and the .deb: every file a desktop program installs, the man
# page, desktop-file-validate, appstreamcli and lintian (no error) on the
# package cpack builds (tests/package/check_package.sh).
find_program(STUN_LINTIAN lintian)
if(STUN_LINTIAN)
  add_test(NAME package/deb
           COMMAND ${PROJECT_SOURCE_DIR}/tests/package/check_package.sh ${PROJECT_BINARY_DIR}
                   ${PROJECT_BINARY_DIR}/tests/package)
  set_tests_properties(package/deb PROPERTIES TIMEOUT 900 RUN_SERIAL TRUE)
else()
  message(WARNING "lintian not found: no package/deb test (scripts/setup.sh --test installs it)")
endif()
