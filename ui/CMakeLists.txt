# ui: Qt Widgets / Charts views, chart builders, report writer, and the
# QThread bridge to core jobs. Links core; core never links Qt.

set(CMAKE_AUTOMOC ON)
add_library(stun_ui STATIC job_runner.h job_runner.cpp)
target_include_directories(stun_ui PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(stun_ui PUBLIC stun_jobs Qt6::Core)
