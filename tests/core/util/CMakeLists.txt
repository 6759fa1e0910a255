stun_add_test(util util SOURCES util_test.cpp LINKS stun_util)
