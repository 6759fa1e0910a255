#pragma once
// Times the evaluation engine on random data of a chosen size: kNN next to
// one plain matrix product of the same shape in the same process, then every
// metric. Used by `stun bench`.

#include <cstdint>

#include "core/eval/random_benchmark.h"
#include "core/util/progress.h"

namespace stun {

struct EvalBenchmarkResult {
  RandomBenchmarkSpec spec;
  int threads = 0;
  int repeats = 0;
  double generate_s = 0;    // random data (not part of the evaluation)
  double matmul_s = 0;      // best of repeats: one Nq x D times D x Ndb BLAS product
  double knn_s = 0;         // best of repeats: blocked kNN, K = 10
  double positives_s = 0;   // radius search on UTM
  double metrics_s = 0;     // every metric of docs/metrics.md
  double total_eval_s = 0;  // knn + positives + metrics
  // The derived methods (L2, PA, SUE of the kNN's ranking): computing the
  // three, then every metric of the three, and the bytes they hold (their
  // per-query arrays: u and a copy of the top-K).
  double derive_s = 0;
  double derived_metrics_s = 0;
  int64_t derived_bytes = 0;
  double gflops = 0;           // of the plain product
  int64_t peak_rss_bytes = 0;  // the whole process, the reference product included
  // The evaluation's own peak: from the last kNN through the derived
  // methods' metrics (the peak is reset after the reference product), and
  // the bytes of the data it evaluates (descriptors, variances, positions).
  int64_t eval_peak_rss_bytes = 0;
  int64_t data_bytes = 0;
  bool eval_peak_exact = false;    // false: the kernel could not reset the peak
  double recall1 = 0, ece_r1 = 0;  // sanity figures of the evaluated data
};

EvalBenchmarkResult run_eval_benchmark(const RandomBenchmarkSpec& spec, int repeats,
                                       const JobContext& ctx = {});

}  // namespace stun
