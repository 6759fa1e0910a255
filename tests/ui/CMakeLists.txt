set(CMAKE_AUTOMOC ON)
stun_add_test(ui job_runner SOURCES job_runner_test.cpp LINKS stun_ui stun_jobs)
# Charts and the report on the tiny synthetic city (fixture: city_run.h).
add_library(stun_ui_test_fixture STATIC city_run.cpp figure_checks.cpp)
target_link_libraries(stun_ui_test_fixture PUBLIC stun_test_support stun_jobs stun_synth stun_io stun_eval Qt6::Gui)
target_include_directories(stun_ui_test_fixture PUBLIC ${PROJECT_SOURCE_DIR})
stun_add_test(ui charts SOURCES charts_test.cpp LINKS stun_report stun_charts stun_ui_test_fixture)
stun_add_test(ui report SOURCES report_test.cpp LINKS stun_report stun_ui_test_fixture)
add_dependencies(test_ui_report stun)
# The desktop application's widgets on the tiny city (offscreen).
stun_add_test(ui gui SOURCES gui_test.cpp LINKS stun_gui stun_ui_test_fixture)
add_executable(make_city_run_file make_city_run_file.cpp)
target_link_libraries(make_city_run_file PRIVATE stun_ui_test_fixture)
stun_add_test(ui gui_embed SOURCES gui_embed_test.cpp LINKS stun_gui stun_train_jobs stun_train stun_ui_test_fixture)
target_compile_definitions(test_ui_gui_embed PRIVATE QT_NO_KEYWORDS)
add_dependencies(test_ui_gui stun)
# Geometric verification and the accept rule in the window (offscreen).
stun_add_test(ui gui_verify SOURCES gui_verify_test.cpp LINKS stun_gui stun_ui_test_fixture)
