// stun bench: times kNN + every metric against one plain matrix product of
// the same shape, in the same process.

#include <cstdio>
#include <memory>

#include "app/commands.h"
#include "app/terminal.h"
#include "core/jobs/eval_benchmark.h"
#include "core/util/error.h"

namespace stun::cli {
namespace {

// stun bench's options, each field its default.
struct BenchArgs {
  RandomBenchmarkSpec spec;  // --db, --queries, --dim, --sigma-dim
  int64_t seed = 1;
  int repeats = 3;
};

int run_bench(const BenchArgs& a) {
  RandomBenchmarkSpec spec = a.spec;
  spec.seed = uint64_t(a.seed);
  if (spec.sigma_dim > spec.dim) throw StunError("--sigma-dim must be between 1 and --dim");
  TerminalProgress bar;
  EvalBenchmarkResult r = run_eval_benchmark(spec, a.repeats, bar.context());
  bar.finish();
  std::printf(
      "evaluation benchmark: %lld database x %lld queries x %lld dims, %d threads, best of %d\n",
      (long long)spec.num_db, (long long)spec.num_queries, (long long)spec.dim, r.threads,
      r.repeats);
  std::printf("  plain matrix product   %8.3f s  (%.1f GFLOP/s)\n", r.matmul_s, r.gflops);
  std::printf("  kNN (K = 10, blocked)  %8.3f s  = %.2fx the product\n", r.knn_s,
              r.knn_s / r.matmul_s);
  std::printf("  positives (10 m)       %8.3f s\n", r.positives_s);
  std::printf("  all metrics            %8.3f s\n", r.metrics_s);
  std::printf("  whole evaluation       %8.3f s  = %.2fx the product\n", r.total_eval_s,
              r.total_eval_s / r.matmul_s);
  std::printf(
      "  derived L2, PA, SUE    %8.3f s  (%lld queries, K = 10; %.1f MB of per-query arrays)\n",
      r.derive_s, (long long)spec.num_queries, double(r.derived_bytes) / 1e6);
  std::printf("  their metrics          %8.3f s\n", r.derived_metrics_s);
  const double gib = 1024.0 * 1024 * 1024;
  std::printf(
      "  peak memory (RSS)      %8.2f GiB  evaluation: %.2f GiB = data %.2f GiB + %.2f GiB%s\n",
      double(r.peak_rss_bytes) / gib, double(r.eval_peak_rss_bytes) / gib,
      double(r.data_bytes) / gib, double(r.eval_peak_rss_bytes - r.data_bytes) / gib,
      r.eval_peak_exact ? "" : " (peak not resettable here: includes the product)");
  std::printf("  (data: recall@1 %.3f, ECE_r@1 %.3f; generation %.1f s, not timed above)\n",
              r.recall1, r.ece_r1, r.generate_s);
  return 0;
}

}  // namespace

Run define_bench(CLI::App& cmd) {
  describe(cmd,
           "Evaluation engine benchmark on random unit vectors with clustered UTM positions\n"
           "(defaults: Pittsburgh30k test size, 10,000 database x 7,000 queries x 2048 dims).\n"
           "Prints the kNN time next to one plain matrix product of the same shape, the time of\n"
           "every metric, the ratios, and peak memory.");
  auto a = std::make_shared<BenchArgs>();
  a->spec.sigma_dim = 1;  // one value per image
  using Doc = OptionDoc;
  CliOptions o(cmd);
  o.integer(Doc("db", "N", "database size"), a->spec.num_db);
  o.integer(Doc("queries", "N", "query count"), a->spec.num_queries);
  o.integer(Doc("dim", "D", "descriptor dimension"), a->spec.dim);
  o.integer(
      Doc("sigma-dim", "Ds", "variance width: 1 for one value per image, D for D-wide").at_least(1),
      a->spec.sigma_dim);
  o.integer(Doc("repeats", "R", "timed repetitions, best taken").at_least(1), a->repeats);
  o.integer(Doc("seed", "S", "random seed"), a->seed);
  return [a] { return run_bench(*a); };
}

}  // namespace stun::cli
