// stun bench: times kNN + every metric against one plain matrix product of
// the same shape, in the same process.

#include <cstdio>

#include "app/args.h"
#include "app/commands.h"
#include "app/terminal.h"
#include "core/jobs/eval_benchmark.h"
#include "core/util/error.h"

namespace stun::cli {

int cmd_bench(const Argv& argv) {
  Args a("bench", "stun bench [--db N] [--queries N] [--dim D] [--sigma-dim Ds] [--repeats R]",
         "Evaluation engine benchmark on random unit vectors with clustered UTM positions\n"
         "(defaults: Pittsburgh30k test size, 10,000 database x 7,000 queries x 2048 dims).\n"
         "Prints the kNN time next to one plain matrix product of the same shape, the time of\n"
         "every metric, the ratios, and peak memory.",
         {{"db", "N", "database size (default 10000)"},
          {"queries", "N", "query count (default 7000)"},
          {"dim", "D", "descriptor dimension (default 2048)"},
          {"sigma-dim", "Ds", "variance width (default 1, one value per image; D for D-wide)"},
          {"repeats", "R", "timed repetitions, best taken (default 3)"},
          {"seed", "S", "random seed (default 1)"}});
  if (!a.parse(argv)) return 0;
  RandomBenchmarkSpec spec;
  spec.num_db = a.get_int("db", spec.num_db);
  spec.num_queries = a.get_int("queries", spec.num_queries);
  spec.dim = a.get_int("dim", spec.dim);
  spec.seed = uint64_t(a.get_int("seed", 1));
  spec.sigma_dim = a.get_int("sigma-dim", 1);
  if (spec.sigma_dim < 1 || spec.sigma_dim > spec.dim)
    throw StunError("--sigma-dim must be between 1 and --dim");
  const int repeats = int(a.get_int("repeats", 3));
  if (repeats < 1) throw StunError("--repeats must be at least 1");
  TerminalProgress bar;
  EvalBenchmarkResult r = run_eval_benchmark(spec, repeats, bar.context());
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

}  // namespace stun::cli
