stun_add_test(util util SOURCES util_test.cpp LINKS stun_util LABELS readers)

# In a sanitizer build, two canaries show that the sanitizers are live: each
# test passes only on the sanitizer's own report and a failing exit.
if(STUN_SANITIZE)
  add_executable(sanitizer_canary sanitizer_canary.cpp)
  foreach(kind heap ub)
    add_test(NAME util/sanitizer_canary_${kind} COMMAND sanitizer_canary ${kind})
    set_tests_properties(util/sanitizer_canary_${kind} PROPERTIES LABELS readers)
  endforeach()
  set_tests_properties(util/sanitizer_canary_heap PROPERTIES
    PASS_REGULAR_EXPRESSION "AddressSanitizer: heap-buffer-overflow")
  set_tests_properties(util/sanitizer_canary_ub PROPERTIES
    PASS_REGULAR_EXPRESSION "runtime error: signed integer overflow"
    ENVIRONMENT "UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1")
endif()
