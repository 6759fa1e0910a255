# core: the engine. No Qt here: none of these targets links a Qt library.

stun_add_library(stun_util
  SOURCES util/error.cpp util/progress.cpp util/atomic_file.cpp util/threads.cpp util/isolated.cpp
          util/memory.cpp util/storage.cpp util/options.cpp util/text.cpp util/output_set.cpp
  PUBLIC_LINKS Eigen3::Eigen
  LINKS OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json)

stun_add_library(stun_eval
  SOURCES eval/positives.cpp eval/knn.cpp eval/recognition.cpp eval/uncertainty.cpp
          eval/binning.cpp eval/calibration.cpp eval/cleaning.cpp eval/histogram_spread.cpp
          eval/evaluation.cpp eval/table.cpp eval/random_benchmark.cpp eval/pixel_baseline.cpp
          eval/mls.cpp eval/ranking_stream.cpp eval/rank_correlation.cpp eval/derived_uncertainty.cpp eval/decision.cpp eval/accept.cpp
  PUBLIC_LINKS stun_util opencv_core
  LINKS OpenMP::OpenMP_CXX stun_blas nanoflann::nanoflann opencv_imgproc opencv_imgcodecs)
target_precompile_headers(stun_eval PRIVATE <vector> <string> <algorithm> <map> <memory>)

stun_add_library(stun_io
  SOURCES io/place_dataset.cpp io/npy.cpp io/structure_file.cpp io/structure_file_matio.cpp
          io/structure_file_text.cpp io/structure_file_reader.cpp io/structure_file_writer.cpp
          io/folder_layout.cpp io/run_file.cpp io/run_file_checks.cpp io/run_file_writer.cpp
          io/run_file_reader.cpp io/run_file_reader_hdf5.cpp
          io/run_file_reader_groups.cpp io/run_file_rows.cpp io/hdf5_util.cpp io/metrics_json.cpp io/dataset_folder.cpp
          io/csv.cpp io/msls.cpp
  PUBLIC_LINKS stun_eval stun_util nlohmann_json::nlohmann_json
  LINKS PkgConfig::MATIO HDF5::HDF5)

# Retrieval over a dataset partitioned into cities (MSLS): positives and kNN
# within each query's city, pooling cities' runs, a run's slice of queries.
stun_add_library(stun_retrieval
  SOURCES retrieval/pooled_run.cpp
  PUBLIC_LINKS stun_io stun_eval stun_util)
target_precompile_headers(stun_retrieval REUSE_FROM stun_eval)

stun_add_library(stun_jobs
  SOURCES jobs/evaluate_run.cpp jobs/eval_benchmark.cpp jobs/figure_data.cpp
          jobs/nuisance_analysis.cpp jobs/stage_dir.cpp jobs/derived_methods.cpp jobs/stun_pickle.cpp jobs/export.cpp
          jobs/query_condition.cpp jobs/database_stats.cpp
          jobs/method_comparison.cpp jobs/decide.cpp jobs/verify_job.cpp
  PUBLIC_LINKS stun_retrieval stun_verify stun_io stun_eval stun_util
  LINKS stun_pickle OpenMP::OpenMP_CXX stun_blas)
target_precompile_headers(stun_jobs REUSE_FROM stun_eval)

# Geometric verification: local features (SIFT, ORB) and their robust fit.
stun_add_library(stun_verify
  SOURCES verify/local_features.cpp verify/feature_cache.cpp
  PUBLIC_LINKS stun_util opencv_core
  LINKS stun_io stun_eval opencv_features2d opencv_calib3d opencv_imgproc stun_blas HDF5::HDF5)

stun_add_library(stun_synth
  SOURCES synth/city.cpp synth/city_streets.cpp synth/city_buildings.cpp synth/city_objects.cpp
          synth/city_glyphs.cpp synth/render.cpp synth/render_light.cpp synth/render_ground.cpp
          synth/render_sprites.cpp synth/facade.cpp synth/facade_ground.cpp
          synth/facade_shade.cpp synth/sprites.cpp
          synth/capture.cpp synth/synth_job.cpp
  PUBLIC_LINKS stun_util opencv_core
  LINKS opencv_imgproc opencv_imgcodecs stun_io stun_eval nlohmann_json::nlohmann_json)

stun_add_library(stun_model
  SOURCES model/backbone.cpp model/batch_norm.cpp model/stun_net.cpp model/presets.cpp model/losses.cpp model/preprocess.cpp
          model/flops.cpp model/folded_net.cpp
          model/baseline_losses.cpp model/device.cpp model/device_choice.cpp
  PUBLIC_LINKS stun_util torch opencv_core nlohmann_json::nlohmann_json
  LINKS opencv_imgproc)
target_precompile_headers(stun_model PRIVATE <torch/torch.h>)

# Data-parallel jobs on c10d (docs/commands/distributed.md): where a process
# stands in a job (torch-free: the CLI and the jobs' headers), and the
# process group itself (a TCPStore rendezvous, Gloo collectives). Gloo's
# headers come from libgloo-dev; LibTorch carries its implementation.
stun_add_library(stun_dist_config
  SOURCES dist/dist_config.cpp
  PUBLIC_LINKS stun_util)
stun_add_library(stun_dist
  SOURCES dist/world.cpp
  PUBLIC_LINKS stun_dist_config stun_util torch
  LINKS stun_model)
target_precompile_headers(stun_dist REUSE_FROM stun_model)

# core/torchio: its own pickle subset, because LibTorch 1.13's pickle_load
# aborts on OrderedDict. stun_pickle (the zip container, the pickle machine,
# numpy pickles) is torch-free, for the light `stun`; stun_torchio builds
# torch.save files' tensors on it. zlib (when present) reads deflated records.
find_package(ZLIB QUIET)
stun_add_library(stun_pickle
  SOURCES torchio/zip.cpp torchio/pickle.cpp torchio/numpy_pickle.cpp
  PUBLIC_LINKS stun_util
  LINKS $<$<BOOL:${ZLIB_FOUND}>:ZLIB::ZLIB>)
stun_add_library(stun_torchio
  SOURCES torchio/torch_file.cpp
  PUBLIC_LINKS stun_pickle stun_util torch)
if(ZLIB_FOUND)
  target_compile_definitions(stun_pickle PUBLIC STUN_HAVE_ZLIB)
endif()

# Models in use: loading/saving checkpoints, embedding image sets.
stun_add_library(stun_train
  SOURCES train/model_file.cpp train/embed.cpp train/embed_run.cpp train/mining.cpp train/training_run.cpp
          train/epoch_loop.cpp train/worker_threads.cpp train/image_cache.cpp train/steps.cpp train/teacher.cpp train/student.cpp train/epoch_selection.cpp train/pfe.cpp
  PUBLIC_LINKS stun_model stun_io stun_dist stun_util torch nlohmann_json::nlohmann_json
  LINKS stun_retrieval stun_torchio stun_eval)
target_precompile_headers(stun_train REUSE_FROM stun_model)

# The jobs that train or embed, shared by the CLI and the GUI
# (docs/architecture.md "The job contract": core/jobs is the one home of
# jobs): the demo pipeline, the experiment (Table I, the ablation), embedding
# into a run file, training a teacher with live curves. Torch-free headers;
# the GUI calls them through JobRunner.
stun_add_library(stun_train_jobs
  SOURCES jobs/demo.cpp jobs/experiment.cpp jobs/experiment_table.cpp jobs/embed_job.cpp
          jobs/train_job.cpp jobs/train_request.cpp jobs/embed_request.cpp jobs/library_versions.cpp
  PUBLIC_LINKS stun_jobs stun_io stun_model stun_dist_config stun_util nlohmann_json::nlohmann_json
  LINKS stun_train stun_dist stun_synth stun_eval torch stun_blas HDF5::HDF5 PkgConfig::MATIO ${CMAKE_DL_LIBS})
target_precompile_headers(stun_train_jobs REUSE_FROM stun_model)
