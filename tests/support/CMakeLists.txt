# What several test programs share: the error expectation (header only) and
# the tiny synthetic city.
add_library(stun_test_support STATIC tiny_city.cpp)
target_include_directories(stun_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(stun_test_support PUBLIC stun_io PRIVATE stun_synth)
