// Adding a method to a run file (the GUI's File > Train "add the result to
// the open run"), measured: the time and the peak resident memory against
// the size of the run's stored descriptors. The run's methods are copied a
// block of rows at a time, so memory should stay near the model and one
// block however large the run is.
//
//   bench_add_run RUN.h5 CHECKPOINT [--threads N]
//
// RUN.h5 is copied beside itself first and the copy is the one added to;
// the run's images (its /dataset roots) must be on disk.

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>

#include "core/io/run_file.h"
#include "core/jobs/embed_job.h"
#include "core/model/device_choice.h"
#include "core/util/error.h"
#include "core/util/memory.h"
#include "core/util/threads.h"

namespace fs = std::filesystem;
using namespace stun;

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: bench_add_run RUN.h5 CHECKPOINT [--threads N]\n");
    return 2;
  }
  const fs::path run = argv[1], checkpoint = argv[2];
  int threads = 0;
  if (argc == 5 && std::string(argv[3]) == "--threads") threads = std::stoi(argv[4]);
  use_thread_count_in_torch();
  set_thread_count(threads);
  try {
    const RunFile shapes = read_run_file(run, RunReadOptions(false));
    int64_t stored = 0;
    for (const MethodRecord& m : shapes.methods) {
      const int64_t db_rows = shapes.dataset.num_db(), q_rows = shapes.dataset.num_queries();
      stored += 4 * (db_rows + q_rows) * (m.dim + m.sigma_dim);
    }
    const fs::path copy = run.parent_path() / ("bench-add-" + run.filename().string());
    fs::copy_file(run, copy, fs::copy_options::overwrite_existing);
    reset_peak_rss();
    const int64_t rss_before = current_rss_bytes();
    const auto t0 = std::chrono::steady_clock::now();
    const auto names = add_to_run_file(copy, {checkpoint}, 2);
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("run: %lld database images, %lld queries, %zu methods, %.0f MB of descriptors\n",
                (long long)shapes.dataset.num_db(), (long long)shapes.dataset.num_queries(),
                shapes.methods.size(), double(stored) / 1e6);
    std::printf("added %s in %.1f s\n", names.front().c_str(), secs);
    std::printf("resident memory: %.0f MB before, peak %.0f MB while adding\n",
                double(rss_before) / 1e6, double(peak_rss_bytes()) / 1e6);
    fs::remove(copy);
  } catch (const StunError& e) {
    std::fprintf(stderr, "bench_add_run: %s\n", e.what());
    return 1;
  }
  return 0;
}
