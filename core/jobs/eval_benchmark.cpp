#include "core/jobs/eval_benchmark.h"

#include <cblas.h>

#include <algorithm>
#include <chrono>
#include <vector>

#include "core/eval/evaluation.h"
#include "core/eval/knn.h"
#include "core/eval/positives.h"
#include "core/jobs/derived_methods.h"
#include "core/util/clock.h"
#include "core/util/memory.h"
#include "core/util/threads.h"

namespace stun {
namespace {}  // namespace

EvalBenchmarkResult run_eval_benchmark(const RandomBenchmarkSpec& spec, int repeats,
                                       const JobContext& ctx) {
  EvalBenchmarkResult res;
  res.spec = spec;
  res.threads = thread_count();
  res.repeats = std::max(1, repeats);
  auto t0 = std::chrono::steady_clock::now();
  ctx.report("generate", 0, 1);
  RandomBenchmark data = make_random_benchmark(spec);
  res.generate_s = seconds_since(t0);
  auto bytes_of = [](const auto& m) { return int64_t(m.data.size() * sizeof(m.data[0])); };
  res.data_bytes = bytes_of(data.db_mu) + bytes_of(data.q_mu) + bytes_of(data.db_sigma_sq) +
                   bytes_of(data.q_sigma_sq) + bytes_of(data.utm_db) + bytes_of(data.utm_q);

  res.matmul_s = res.knn_s = 1e300;
  Retrieval r;
  const int64_t nq = spec.num_queries, ndb = spec.num_db, dim = spec.dim;
  for (int i = 0; i < res.repeats; ++i) {
    ctx.check_stop();
    ctx.report("matmul", i, res.repeats);
    {
      // The reference: one BLAS product Q (Nq x D) times DB^T into an output
      // whose pages are already mapped (written before the clock starts), so
      // it times the arithmetic alone, as the strictest anchor for the kNN.
      std::vector<float> out(size_t(nq * ndb), 0.0f);
      t0 = std::chrono::steady_clock::now();
      cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, int(nq), int(ndb), int(dim), 1.0f,
                  data.q_mu.data.data(), int(dim), data.db_mu.data.data(), int(dim), 0.0f,
                  out.data(), int(ndb));
      res.matmul_s = std::min(res.matmul_s, seconds_since(t0));
      res.peak_rss_bytes = std::max(res.peak_rss_bytes, peak_rss_bytes());
    }
    // The reference product's Nq x Ndb output is gone: what follows is the
    // evaluation's own memory.
    res.eval_peak_exact = reset_peak_rss();
    t0 = std::chrono::steady_clock::now();
    r = knn_search(data.db_mu, data.q_mu, KnnOptions{}, ctx);
    res.knn_s = std::min(res.knn_s, seconds_since(t0));
  }
  t0 = std::chrono::steady_clock::now();
  Positives p = positives_within_radius(data.utm_db, data.utm_q, 10.0, ctx);
  res.positives_s = seconds_since(t0);
  t0 = std::chrono::steady_clock::now();
  MethodEvaluation e = evaluate_method(r, p, &data.q_sigma_sq);
  res.metrics_s = seconds_since(t0);
  res.total_eval_s = res.knn_s + res.positives_s + res.metrics_s;

  // The derived methods of the same ranking, as a run opened with the
  // defaults has them.
  {
    RunFile run;
    run.dataset.utm_db = std::move(data.utm_db);
    run.dataset.utm_q = std::move(data.utm_q);
    MethodRecord base;
    base.name = "random";
    base.dim = spec.dim;
    base.retrieval = r;
    run.methods.push_back(std::move(base));
    ctx.report("derived", 0, 1);
    t0 = std::chrono::steady_clock::now();
    add_derived_methods(run, {});
    res.derive_s = seconds_since(t0);
    t0 = std::chrono::steady_clock::now();
    EvalOptions eo;
    for (const MethodRecord& m : run.methods) {
      if (!m.is_derived()) continue;
      evaluate_method_u(m.retrieval, p, &m.q_u, eo);
      res.derived_bytes +=
          int64_t(m.q_u.size() * sizeof(double) + m.retrieval.preds.data.size() * sizeof(int64_t) +
                  m.retrieval.dists.data.size() * sizeof(float));
    }
    res.derived_metrics_s = seconds_since(t0);
  }
  res.gflops =
      2.0 * double(spec.num_queries) * double(spec.num_db) * double(spec.dim) / res.matmul_s / 1e9;
  res.recall1 = e.recall.at(1);
  if (const Calibration* c = e.calibration.find({MetricSpec::Kind::Recall, 1})) res.ece_r1 = c->ece;
  res.eval_peak_rss_bytes = peak_rss_bytes();
  res.peak_rss_bytes = std::max(res.peak_rss_bytes, res.eval_peak_rss_bytes);
  return res;
}

}  // namespace stun
