# app: the `stun` executables. Argument parsing and dispatch only; the work is
# in core (and ui for the GUI).
#
# Two executables from one main.cpp (app/full_binary.h):
#   stun       links neither LibTorch, Qt nor OpenCV's codecs; runs eval, info,
#              bench and import, and hands every other command (and info of a
#              model or an image) to stun-full (execv);
#   stun-full  every command.
# So `stun eval` starts in milliseconds instead of LibTorch's 0.7 s.

# The commands without LibTorch or Qt.
add_library(stun_cli_light STATIC cli.cpp terminal.cpp address_limit.cpp print_metrics.cpp cmd_eval.cpp cmd_info.cpp
            cmd_bench.cpp cmd_import.cpp cmd_decide.cpp dataset_args.cpp derived_args.cpp full_binary.cpp
            man_page.cpp)
target_include_directories(stun_cli_light PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(stun_cli_light PUBLIC stun_jobs stun_synth stun_io stun_eval stun_pickle
                      stun_util CLI11::CLI11)

# The commands that train, embed or draw.
add_library(stun_cli STATIC cmd_demo.cpp cmd_synth.cpp cmd_embed.cpp cmd_train.cpp cmd_report.cpp
            cmd_gui.cpp qt_app.cpp cmd_experiment.cpp cmd_export.cpp cmd_verify.cpp launcher.cpp)
target_link_libraries(stun_cli PUBLIC stun_cli_light stun_train_jobs stun_train stun_model
                      stun_synth stun_report stun_gui)
# Qt's `slots` keyword macro collides with LibTorch's IValue::slots() where a
# command includes both (demo: training + report).
target_compile_definitions(stun_cli PRIVATE QT_NO_KEYWORDS)

add_executable(stun main.cpp info_light.cpp lazy_blas.cpp)
target_link_libraries(stun PRIVATE stun_cli_light ${CMAKE_DL_LIBS})
# The BLAS is loaded on first use, after the address-space limit is checked
# (address_limit.h): OpenBLAS's load-time constructor hangs under too small
# a limit.
set_target_properties(stun PROPERTIES STUN_LAZY_BLAS ON)
# Only the shared libraries `stun` calls: OpenCV's codecs (and GDAL behind
# them) are linked by stun_eval for code the light commands never reach.
target_link_options(stun PRIVATE "LINKER:--as-needed")

add_executable(stun-full main.cpp info_full.cpp)
target_compile_definitions(stun-full PRIVATE STUN_FULL_BINARY QT_NO_KEYWORDS)
target_link_libraries(stun-full PRIVATE stun_cli)
# `stun` hands commands to the stun-full beside it: build them together.
add_dependencies(stun stun-full)

include(GNUInstallDirs)
install(TARGETS stun RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS stun-full RUNTIME DESTINATION ${CMAKE_INSTALL_LIBEXECDIR}/stun)
