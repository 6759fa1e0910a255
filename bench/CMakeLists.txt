# Benchmarks that print their figures (not tests: timings flake on a busy
# machine). Built with the test suite so they never rot.

# ResNet-50-GeM inference, this project's LibTorch network against PyTorch
# (python3-torch) on the same weights and thread count, in one run.
add_executable(bench_inference inference_bench.cpp)
target_link_libraries(bench_inference PRIVATE stun_train)
target_include_directories(bench_inference PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(bench_inference PRIVATE
  STUN_TRAIN_REFERENCE="${PROJECT_SOURCE_DIR}/bench/train_reference.py")

# One teacher and one student training step, this project against PyTorch
# eager (python3-torch) on the same nets, weights, inputs and threads.
add_executable(bench_train train_bench.cpp)
target_link_libraries(bench_train PRIVATE stun_train)
target_include_directories(bench_train PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(bench_train PRIVATE
  STUN_TRAIN_REFERENCE="${PROJECT_SOURCE_DIR}/bench/train_reference.py")

# The desktop application on a Pittsburgh30k-sized random run: open time,
# re-binning, sorting and filtering response.
add_executable(bench_gui gui_bench.cpp)
target_link_libraries(bench_gui PRIVATE stun_gui stun_jobs stun_eval stun_io)

# The synthetic city's renderer, milliseconds per image on one thread.
add_executable(bench_render render_bench.cpp)
target_link_libraries(bench_render PRIVATE stun_synth opencv_imgcodecs)
target_include_directories(bench_render PRIVATE ${PROJECT_SOURCE_DIR})

# Adding a method to a run file: time and peak memory against the size of
# the run's stored descriptors (copied block by block).
add_executable(bench_add_run add_run_bench.cpp)
target_link_libraries(bench_add_run PRIVATE stun_train_jobs)
target_include_directories(bench_add_run PRIVATE ${PROJECT_SOURCE_DIR})

# Geometric verification: SIFT images/s and pair verifications/s on 640 x 480
# views, against OpenCV's Python bindings (python3-opencv) on the same images.
add_executable(bench_verify verify_bench.cpp)
target_link_libraries(bench_verify PRIVATE stun_verify stun_synth opencv_imgcodecs OpenMP::OpenMP_CXX)
target_include_directories(bench_verify PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(bench_verify PRIVATE
  STUN_VERIFY_REFERENCE="${PROJECT_SOURCE_DIR}/bench/verify_reference.py")

# stun verify at Pittsburgh30k size (10,000 + 7,000 rendered 640 x 480
# views, top-10): seconds per phase, peak memory, the warm cache's rerun.
add_executable(bench_verify_scale verify_scale_bench.cpp)
target_link_libraries(bench_verify_scale PRIVATE stun_jobs stun_synth opencv_imgcodecs OpenMP::OpenMP_CXX)
target_include_directories(bench_verify_scale PRIVATE ${PROJECT_SOURCE_DIR})
