# Helpers so every folder declares its library and tests the same way.
#
# stun_add_library(NAME SOURCES ... [LINKS ...] [PUBLIC_LINKS ...])
#   A static library rooted at the repository so includes read "core/eval/knn.h".
# stun_add_test(FOLDER NAME SOURCES ... LINKS ...)
#   A QtTest executable registered with CTest as "<FOLDER>/<NAME>", so
#   `ctest -R eval/` runs one folder's tests.

function(stun_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LINKS;PUBLIC_LINKS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC ${ARG_PUBLIC_LINKS} PRIVATE ${ARG_LINKS})
  # Core libraries have no Qt: no moc pass over them.
  set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE ON AUTOMOC OFF AUTOUIC OFF
                                           AUTORCC OFF)
endfunction()

function(stun_add_test folder name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LINKS;ENVIRONMENT;LABELS" ${ARGN})
  set(target "test_${folder}_${name}")
  string(REPLACE "/" "_" target "${target}")
  add_executable(${target} ${ARG_SOURCES})
  target_link_libraries(${target} PRIVATE Qt6::Test ${ARG_LINKS})
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR})
  add_test(NAME "${folder}/${name}" COMMAND ${target})
  set(env "QT_QPA_PLATFORM=offscreen"
          "STUN_BINARY=$<TARGET_FILE:stun>"
          "STUN_TEST_SOURCE_DIR=${PROJECT_SOURCE_DIR}/tests"
          ${ARG_ENVIRONMENT})
  if(STUN_SANITIZE)
    list(APPEND env "ASAN_OPTIONS=detect_leaks=1:strict_string_checks=1"
         "UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1")
  endif()
  set_tests_properties("${folder}/${name}" PROPERTIES ENVIRONMENT "${env}" TIMEOUT 600)
  if(ARG_LABELS)
    set_tests_properties("${folder}/${name}" PROPERTIES LABELS "${ARG_LABELS}")
  endif()
endfunction()
