set(CMAKE_AUTOMOC ON)
stun_add_test(ui job_runner SOURCES job_runner_test.cpp LINKS stun_ui stun_jobs)
