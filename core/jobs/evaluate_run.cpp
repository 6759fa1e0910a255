#include "core/jobs/evaluate_run.h"

#include <algorithm>
#include <cmath>

#include "core/eval/knn.h"
#include "core/eval/positives.h"
#include "core/retrieval/pooled_run.h"
#include "core/util/error.h"

namespace stun {

void validate_descriptors(const MethodDescriptors& m, const PlaceDataset& d) {
  const std::string& w = m.name;
  if (m.db_mu.rows != d.num_db()) {
    throw StunError(w + ": database descriptors have " + std::to_string(m.db_mu.rows) +
                    " rows but the dataset has " + std::to_string(d.num_db()) + " database images");
  }
  if (m.q_mu.rows != d.num_queries()) {
    throw StunError(w + ": query descriptors have " + std::to_string(m.q_mu.rows) +
                    " rows but the dataset has " + std::to_string(d.num_queries()) + " queries");
  }
  if (m.db_mu.cols != m.q_mu.cols) {
    throw StunError(w + ": database descriptors have D = " + std::to_string(m.db_mu.cols) +
                    " but query descriptors have D = " + std::to_string(m.q_mu.cols));
  }
  if (m.db_mu.cols < 1) throw StunError(w + ": descriptors have no dimensions");
  require_finite(m.db_mu, w + " database descriptors");
  require_finite(m.q_mu, w + " query descriptors");
  const bool has_q = m.q_sigma_sq.cols > 0, has_db = m.db_sigma_sq.cols > 0;
  if (has_db && !has_q) {
    throw StunError(w +
                    ": database variances without query variances (the per-query "
                    "uncertainty needs the query variances)");
  }
  if (has_q && m.q_sigma_sq.rows != m.q_mu.rows) {
    throw StunError(w + ": query variances have " + std::to_string(m.q_sigma_sq.rows) +
                    " rows but there are " + std::to_string(m.q_mu.rows) + " query descriptors");
  }
  if (has_db && m.db_sigma_sq.rows != m.db_mu.rows) {
    throw StunError(w + ": database variances have " + std::to_string(m.db_sigma_sq.rows) +
                    " rows but there are " + std::to_string(m.db_mu.rows) +
                    " database descriptors");
  }
  if (has_q && has_db && m.q_sigma_sq.cols != m.db_sigma_sq.cols) {
    throw StunError(w + ": query variances have Ds = " + std::to_string(m.q_sigma_sq.cols) +
                    " but database variances have Ds = " + std::to_string(m.db_sigma_sq.cols));
  }
  for (const MatrixF* s : {&m.q_sigma_sq, &m.db_sigma_sq}) {
    if (s->cols == 0) continue;
    require_finite(*s, w + (s == &m.q_sigma_sq ? " query variances" : " database variances"));
    for (float v : s->data) {
      if (v < 0.0f) throw StunError(w + ": a variance is negative (" + std::to_string(v) + ")");
    }
  }
}

RunFile build_run(const PlaceDataset& dataset, std::vector<MethodDescriptors> methods,
                  double radius_m, int64_t k, const JobContext& ctx) {
  validate_dataset(dataset, dataset.name.empty() ? "dataset" : dataset.name);
  RunFile run;
  run.dataset = dataset;
  run.radius_m = radius_m;
  const std::optional<Partition> partition = partition_of(dataset);
  run.positives = partitioned_positives(dataset, partition, radius_m, ctx);
  for (auto& m : methods) {
    validate_descriptors(m, dataset);
    MethodRecord rec;
    rec.name = m.name;
    rec.kind = m.kind;
    KnnOptions ko;
    ko.k = k;
    rec.retrieval = partitioned_knn(m.db_mu, m.q_mu, ko, partition, ctx);
    rec.db_mu = std::move(m.db_mu);
    rec.q_mu = std::move(m.q_mu);
    rec.db_sigma_sq = std::move(m.db_sigma_sq);
    rec.q_sigma_sq = std::move(m.q_sigma_sq);
    rec.dim = rec.q_mu.cols;
    rec.sigma_dim = rec.q_sigma_sq.cols;
    run.methods.push_back(std::move(rec));
  }
  return run;
}

nlohmann::ordered_json EvaluatedRun::to_json() const {
  std::vector<NamedEvaluation> named;
  for (const auto& m : methods) {
    const auto it = derived_from.find(m.first);
    named.push_back({m.first, &m.second, it == derived_from.end() ? "" : it->second});
  }
  return metrics_to_json(info, named);
}

EvaluatedRun evaluate_run(const RunFile& run, const EvaluateRunOptions& opt,
                          const JobContext& ctx) {
  EvaluatedRun out;
  const double radius = opt.radius_m.value_or(run.radius_m);
  // A pooled run (MSLS cities) keeps positives and rankings within each city.
  const std::optional<Partition> partition = partition_of(run.dataset);
  if (opt.radius_m && std::fabs(*opt.radius_m - run.radius_m) > 1e-12) {
    out.positives = partitioned_positives(run.dataset, partition, radius, ctx);
  } else {
    out.positives = run.positives;
  }
  std::vector<const MethodRecord*> chosen;
  if (opt.methods.empty()) {
    for (const auto& m : run.methods) chosen.push_back(&m);
  } else {
    for (const auto& name : opt.methods) {
      const MethodRecord* m = run.find_method(name);
      if (!m) {
        std::string known;
        for (const auto& k : run.methods) known += (known.empty() ? "" : ", ") + k.name;
        throw StunError("no method '" + name + "' in the run (it has: " + known + ")");
      }
      chosen.push_back(m);
    }
  }
  if (chosen.empty()) throw StunError("the run holds no methods to evaluate");
  out.info.name = run.dataset.name;
  out.info.split = run.dataset.split;
  out.info.radius_m = radius;
  for (const MethodRecord* m : chosen) {
    ctx.check_stop();
    ctx.report("metrics", double(out.methods.size()), double(chosen.size()));
    Retrieval r = m->retrieval;
    const int max_n = *std::max_element(opt.eval.n_values.begin(), opt.eval.n_values.end());
    // A derived method ranks as its base does, so a deeper ranking comes
    // from the base's descriptors. (An MLS-ranked method keeps its own
    // retrieval: L2 kNN would change it.)
    const MethodRecord* ranker = m->is_derived() ? run.find_method(m->base) : m;
    if (r.k() < max_n && ranker && !ranker->q_mu.empty() && !ranker->db_mu.empty() &&
        ranker->kind != "pfe_mls") {
      KnnOptions ko;
      ko.k = max_n;
      r = partitioned_knn(ranker->db_mu, ranker->q_mu, ko, partition, ctx);
      // A re-ranked method keeps its own order of the top-k it re-ranked
      // (a permutation of the base's), the deeper ranks the base's.
      for (int64_t q = 0; q < r.num_queries() && m->reranked_k > 0; ++q) {
        for (int64_t j = 0; j < std::min(m->reranked_k, r.k()); ++j) {
          r.preds(q, j) = m->retrieval.preds(q, j);
          r.dists(q, j) = m->retrieval.dists(q, j);
        }
      }
    }
    try {
      if (m->is_derived()) {
        out.derived_from[m->name] = m->base;
        out.methods.emplace_back(m->name, evaluate_method_u(r, out.positives, &m->q_u, opt.eval));
      } else {
        const MatrixF* sigma = m->q_sigma_sq.cols > 0 ? &m->q_sigma_sq : nullptr;
        out.methods.emplace_back(m->name, evaluate_method(r, out.positives, sigma, opt.eval));
      }
    } catch (const StunError& e) {
      throw StunError("method '" + m->name + "': " + e.what());
    }
  }
  const MethodEvaluation& first = out.methods.front().second;
  out.info.num_queries = first.num_queries;
  out.info.num_evaluated = first.num_evaluated;
  out.info.num_culled = first.num_culled;
  ctx.report("metrics", double(chosen.size()), double(chosen.size()));
  return out;
}

std::vector<std::pair<std::string, EvaluatedRun>> evaluate_cities(const RunFile& run,
                                                                  const EvaluateRunOptions& opt,
                                                                  const JobContext& ctx) {
  std::vector<std::pair<std::string, EvaluatedRun>> out;
  const std::optional<Partition> p = partition_of(run.dataset);
  if (!p) return out;
  for (size_t g = 0; g < p->names.size(); ++g) {
    if (p->q[g].empty()) continue;
    const RunFile city = city_run(run, *p, g);
    try {
      out.emplace_back(p->names[g], evaluate_run(city, opt, ctx));
    } catch (const StunError& e) {
      throw StunError("city '" + p->names[g] + "': " + e.what());
    }
  }
  return out;
}

}  // namespace stun
