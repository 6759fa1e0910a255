// stun demo: the embedded default job. Until the synthetic city and the
// models exist it runs the evaluation demo: random descriptors with known
// structure -> run file -> every metric -> Table I and the metrics JSON.

#include <filesystem>
#include <iostream>
#include <numeric>
#include <random>

#include "app/args.h"
#include "app/commands.h"
#include "app/print_metrics.h"
#include "app/terminal.h"
#include "core/eval/random_benchmark.h"
#include "core/jobs/evaluate_run.h"
#include "core/util/error.h"

namespace stun::cli {
namespace fs = std::filesystem;
namespace {

// Three methods over one random city: variances that track the query noise,
// the same variances shuffled across queries (uninformative), and none.
RunFile make_demo_run(const JobContext& ctx) {
  RandomBenchmarkSpec spec;
  spec.num_db = 4000;
  spec.num_queries = 2000;
  spec.dim = 256;
  spec.num_clusters = 12;
  spec.noise_max = 20.0;
  spec.seed = 2026;
  RandomBenchmark b = make_random_benchmark(spec);
  PlaceDataset d;
  d.name = "random-city";
  d.split = "test";
  d.utm_db = b.utm_db;
  d.utm_q = b.utm_q;
  for (int64_t i = 0; i < spec.num_db; ++i) d.db_images.push_back("");
  for (int64_t i = 0; i < spec.num_queries; ++i) d.q_images.push_back("");

  MethodDescriptors informed{"noisy-views", "external",    b.db_mu,
                             b.q_mu,        b.db_sigma_sq, b.q_sigma_sq};
  MethodDescriptors shuffled{"shuffled-variance", "external",  b.db_mu, b.q_mu,
                             b.db_sigma_sq,       b.q_sigma_sq};
  std::vector<int64_t> perm(size_t(spec.num_queries));
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), std::mt19937_64(7));
  for (int64_t q = 0; q < spec.num_queries; ++q) {
    std::copy(b.q_sigma_sq.row(perm[size_t(q)]), b.q_sigma_sq.row(perm[size_t(q)]) + spec.dim,
              shuffled.q_sigma_sq.row(q));
  }
  MethodDescriptors plain{"deterministic", "external", b.db_mu, b.q_mu, MatrixF(), MatrixF()};
  std::vector<MethodDescriptors> methods;
  methods.push_back(std::move(informed));
  methods.push_back(std::move(shuffled));
  methods.push_back(std::move(plain));
  return build_run(d, std::move(methods), 10.0, 10, ctx);
}

}  // namespace

int cmd_demo(const Argv& argv) {
  Args a(
      "demo", "stun demo [--out DIR] [--no-gui]",
      "The embedded default job. This version runs the evaluation demo: a random city of\n"
      "4,000 database and 2,000 query descriptors (D = 256) with three methods (variances\n"
      "that track the query noise, the same variances shuffled, none), written as a run file\n"
      "and evaluated with every metric. Re-running reuses DIR/run.h5.",
      {{"out", "DIR", "output folder (default: stun-demo)"},
       {"no-gui", "", "do not open the GUI (this version has no GUI yet; accepted for scripts)"}});
  if (!a.parse(argv)) return 0;
  const fs::path out = a.get_or("out", "stun-demo");
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) throw StunError(out.string() + ": cannot create folder: " + ec.message());
  const fs::path run_path = out / "run.h5";
  TerminalProgress bar;
  RunFile run;
  if (fs::exists(run_path)) {
    std::cout << "reusing " << run_path.string() << "\n";
    run = read_run_file(run_path);
  } else {
    run = make_demo_run(bar.context());
    write_run_file(run_path, run);
    bar.finish();
    std::cout << "wrote " << run_path.string() << "\n";
  }
  EvaluatedRun result = evaluate_run(run, {}, bar.context());
  bar.finish();
  std::cout << "\n";
  print_evaluation(std::cout, result);
  const fs::path json = out / "metrics.json";
  write_metrics_json(json, result.to_json());
  std::cout << "\nmetrics JSON: " << json.string() << "\n";
  return 0;
}

}  // namespace stun::cli
