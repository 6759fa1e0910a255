# ui: Qt Widgets / Charts views, chart builders, report writer, and the
# QThread bridge to core jobs. Links core; core never links Qt.

set(CMAKE_AUTOMOC ON)
add_library(stun_ui STATIC job_runner.h job_runner.cpp)
target_include_directories(stun_ui PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(stun_ui PUBLIC stun_jobs Qt6::Core)

# Chart builders shared by the GUI views and the headless report, and their
# PNG / SVG / PDF export. No torch header in their interfaces.
find_package(Qt6 REQUIRED COMPONENTS Charts Svg)
add_library(stun_charts STATIC
  charts/style.cpp charts/figure.cpp charts/method_data.cpp charts/export.cpp
  charts/calibration_charts.cpp charts/curve_charts.cpp charts/gallery.cpp charts/map_chart.cpp
  charts/attribute_charts.cpp charts/database_charts.cpp charts/match_figure.cpp)
target_include_directories(stun_charts PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(stun_charts PUBLIC stun_jobs stun_verify stun_eval Qt6::Charts Qt6::Widgets Qt6::Gui
                      PRIVATE Qt6::Svg opencv_imgproc)

# The report writer (`stun report`, and the GUI's "export all figures").
add_library(stun_report STATIC report/report_writer.cpp report/report_figures.cpp)
target_include_directories(stun_report PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(stun_report PUBLIC stun_charts stun_jobs)

# The desktop application (`stun gui`): the views over a run file, built on
# the chart builders above. Its training and embedding jobs are core's
# (stun_train_jobs, behind torch-free headers), run through JobRunner.
# The icon, style sheet and About text (resources/stun.qrc), initialised by
# gui/resources.cpp.
qt_add_resources(STUN_QRC_SOURCES ${PROJECT_SOURCE_DIR}/resources/stun.qrc)
# The views (gui/*_view.cpp, gui/*_views.cpp; gui/view.h) are found here, so
# a new view is its file and its line in gui/views.def.
file(GLOB STUN_GUI_VIEW_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gui/*_view.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/gui/*_views.cpp)
add_library(stun_gui STATIC ${STUN_QRC_SOURCES} ${STUN_GUI_VIEW_SOURCES} gui/resources.cpp
  gui/message.cpp gui/session.cpp gui/image_cache.cpp gui/query_model.cpp gui/job_status_bar.cpp
  gui/start_page.cpp gui/recent_files.cpp gui/job_dialogs.cpp gui/query_selection.cpp
  gui/view.cpp gui/view_state.cpp gui/views.cpp
  gui/demo_dialog.cpp gui/main_window.cpp gui/main_window_jobs.cpp gui/main_window_methods.cpp
  gui/main_window_search.cpp gui/main_window_compare.cpp gui/main_window_slice.cpp
  gui/main_window_parts.cpp gui/match_window.cpp)
target_include_directories(stun_gui PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(stun_gui PUBLIC stun_report stun_charts stun_ui Qt6::Widgets
                      PRIVATE stun_train_jobs stun_eval stun_io)
# Where `cmake --install` puts the user guide (Help > User guide looks there
# too, after the places relative to the executable).
target_compile_definitions(stun_gui PRIVATE STUN_INSTALL_DOCDIR="${CMAKE_INSTALL_PREFIX}/${STUN_INSTALL_DOCDIR}")
# The GUI's code is not on a hot path: keep libstdc++'s precondition checks
# (bounds, std::clamp's range) on in every build, so a misuse aborts in the
# tests instead of reading past a buffer on a user's machine.
foreach(target stun_ui stun_charts stun_gui)
  target_compile_definitions(${target} PRIVATE _GLIBCXX_ASSERTIONS)
endforeach()
