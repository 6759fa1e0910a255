# app: the `stun` executable. Argument parsing and dispatch only; the work is
# in core (and ui for the GUI).

add_library(stun_cli STATIC args.cpp terminal.cpp print_metrics.cpp cmd_eval.cpp cmd_info.cpp
            cmd_bench.cpp cmd_demo.cpp cmd_synth.cpp cmd_embed.cpp cmd_train_teacher.cpp
            cmd_train_student.cpp dataset_args.cpp cmd_report.cpp cmd_gui.cpp qt_app.cpp
            cmd_train_baseline.cpp cmd_experiment.cpp derived_args.cpp
            cmd_import.cpp cmd_export.cpp)
target_include_directories(stun_cli PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(stun_cli PUBLIC stun_train_jobs stun_train stun_jobs stun_synth stun_io stun_eval stun_util
                      stun_report stun_gui)

add_executable(stun main.cpp)
target_link_libraries(stun PRIVATE stun_cli)
# Qt's `slots` keyword macro collides with LibTorch's IValue::slots() where a
# command includes both (demo: training + report).
target_compile_definitions(stun_cli PRIVATE QT_NO_KEYWORDS)

include(GNUInstallDirs)
install(TARGETS stun RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
