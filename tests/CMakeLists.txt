# Tests mirror core/, ui/ and app/. Each is a QtTest executable registered as
# "<folder>/<name>" (cmake/StunHelpers.cmake).

add_subdirectory(support)
add_subdirectory(core/eval)
add_subdirectory(core/io)
add_subdirectory(core/synth)
add_subdirectory(ui)
add_subdirectory(app)
add_subdirectory(core/model)
add_subdirectory(core/torchio)
add_subdirectory(core/train)
add_subdirectory(core/jobs)
add_subdirectory(core/util)
add_subdirectory(fuzz)
