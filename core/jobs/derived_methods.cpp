#include "core/jobs/derived_methods.h"

#include <algorithm>
#include <cstdio>

#include "core/util/error.h"

namespace stun {

std::vector<std::string> default_derived_bases(const RunFile& run) {
  std::vector<std::string> out;
  for (const auto& m : run.methods) {
    if (!m.is_derived() && m.sigma_dim == 0) out.push_back(m.name);
  }
  return out;
}

std::string derived_name(const std::string& base, DerivedKind kind) {
  return base + ":" + to_string(kind);
}

void remove_derived_methods(RunFile& run) {
  run.methods.erase(std::remove_if(run.methods.begin(), run.methods.end(),
                                   [](const MethodRecord& m) { return m.is_derived(); }),
                    run.methods.end());
}

namespace {

// The base's ranking with squared L2 distances: its own retrieval, or for
// pfe_mls (ranked by -MLS) the distances of its means along its ranking.
Retrieval l2_ranking(const MethodRecord& m) {
  if (m.kind != "pfe_mls") return m.retrieval;
  if (m.q_mu.empty() || m.db_mu.empty()) {
    throw StunError("method '" + m.name +
                    "' ranks by MLS score, so its derived uncertainties need its descriptors, "
                    "which were not loaded");
  }
  Retrieval r = m.retrieval;
  const int64_t d = m.q_mu.cols;
  for (int64_t q = 0; q < r.num_queries(); ++q) {
    const float* a = m.q_mu.row(q);
    for (int64_t k = 0; k < r.k(); ++k) {
      const float* b = m.db_mu.row(r.preds(q, k));
      double s = 0.0;
      for (int64_t i = 0; i < d; ++i) {
        const double t = double(a[i]) - double(b[i]);
        s += t * t;
      }
      r.dists(q, k) = float(s);
    }
  }
  return r;
}

std::string formula(DerivedKind k, const SueOptions& s, int64_t stored_k, bool mls) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g", s.slope);
  std::string f;
  switch (k) {
    case DerivedKind::L2:
      f = "training-free: u = d1, the L2 distance to the top-1 match";
      break;
    case DerivedKind::PA:
      f = "training-free: u = d1/d2, the ratio of the L2 distances to the first and second "
          "matches (SUE's PA score)";
      break;
    case DerivedKind::SUE:
      f = "training-free: SUE, the spatial spread of the top-" +
          std::to_string(std::min(s.k, stored_k)) + " database positions weighted by exp(-" + buf +
          (s.squared ? " d^2)" : " d)") +
          (s.cap_m > 0 ? ", offsets capped at " + std::to_string(int64_t(s.cap_m)) + " m" : "");
      break;
  }
  if (mls) f += "; d are the L2 distances of the means along the MLS ranking";
  return f;
}

// The common part of a verified method.
MethodRecord verified_method(const MethodRecord& base, const VerificationRecord& v,
                             const std::string& kind, const std::string& what) {
  MethodRecord m;
  m.name = base.name + ":" + kind;
  m.kind = "derived";
  m.base = base.name;
  m.backbone = base.backbone;
  m.loss = base.loss;
  m.checkpoint = base.checkpoint;
  m.input_size = base.input_size;
  m.dim = std::max<int64_t>(1, base.dim);
  m.notes = "geometric: " + what + " (top-" + std::to_string(v.inliers.cols) + " verified; " +
            v.features + "; " + v.matching + ")";
  return m;
}

double inlier_uncertainty(int64_t inliers) {
  return 1.0 / (1.0 + double(std::max<int64_t>(0, inliers)));
}

}  // namespace

MethodRecord inliers_method(const MethodRecord& base, const VerificationRecord& v) {
  MethodRecord m =
      verified_method(base, v, "inliers", "u = 1/(1 + inliers), the top-1's inlier count");
  m.retrieval = base.retrieval;
  m.q_u.resize(size_t(v.inliers.rows));
  for (int64_t q = 0; q < v.inliers.rows; ++q)
    m.q_u[size_t(q)] = inlier_uncertainty(v.inliers(q, 0));
  return m;
}

MethodRecord rerank_method(const MethodRecord& base, const VerificationRecord& v) {
  MethodRecord m = verified_method(
      base, v, "rerank",
      "the top-k re-ranked by inliers (ties by distance), u = 1/(1 + inliers) of the new top-1");
  m.retrieval = base.retrieval;
  const int64_t k = v.inliers.cols;
  m.reranked_k = k;
  m.q_u.resize(size_t(v.inliers.rows));
  std::vector<int64_t> order(static_cast<size_t>(k));
  for (int64_t q = 0; q < v.inliers.rows; ++q) {
    for (int64_t j = 0; j < k; ++j) order[size_t(j)] = j;
    auto inl = [&](int64_t j) { return std::max<int64_t>(0, v.inliers(q, j)); };
    std::stable_sort(order.begin(), order.end(), [&](int64_t a, int64_t b) {
      if (inl(a) != inl(b)) return inl(a) > inl(b);
      return base.retrieval.dists(q, a) < base.retrieval.dists(q, b);
    });
    for (int64_t j = 0; j < k; ++j) {
      m.retrieval.preds(q, j) = base.retrieval.preds(q, order[size_t(j)]);
      m.retrieval.dists(q, j) = base.retrieval.dists(q, order[size_t(j)]);
    }
    m.q_u[size_t(q)] = inlier_uncertainty(inl(order[0]));
  }
  return m;
}

std::vector<std::string> add_derived_methods(RunFile& run, const DerivedOptions& opt) {
  remove_derived_methods(run);
  std::vector<std::string> notes;
  const std::vector<std::string> bases =
      opt.explicit_bases || !opt.bases.empty() ? opt.bases : default_derived_bases(run);
  const bool insist = opt.strict && (opt.explicit_bases || !opt.bases.empty());
  std::vector<MethodRecord> added;
  for (const std::string& name : bases) {
    const MethodRecord* base = run.find_method(name);
    if (!base) {
      std::string known;
      for (const auto& k : run.methods) known += (known.empty() ? "" : ", ") + k.name;
      throw StunError("no method '" + name +
                      "' to derive uncertainties from (the run has: " + known + ")");
    }
    Retrieval ranking;
    bool have_ranking = false;
    for (DerivedKind kind : opt.kinds) {
      const std::string dn = derived_name(name, kind);
      if (run.find_method(dn)) {
        notes.push_back("'" + dn + "' not derived: the run already stores a method of that name");
        continue;
      }
      const int64_t need = derived_min_k(kind), k = base->retrieval.k();
      if (k < need) {
        const std::string why = "'" + dn + "' is not defined: it needs the " +
                                std::to_string(need) + " nearest database images per query, but '" +
                                name + "' stores K = " + std::to_string(k);
        if (insist) throw StunError(why);
        notes.push_back(why + "; not derived");
        continue;
      }
      if (kind == DerivedKind::SUE && k < opt.sue.k) {
        notes.push_back("'" + dn + "' uses the top " + std::to_string(k) + " matches, not " +
                        std::to_string(opt.sue.k) + ": '" + name +
                        "' stores only K = " + std::to_string(k));
      }
      try {
        if (!have_ranking) {
          ranking = l2_ranking(*base);
          have_ranking = true;
        }
        MethodRecord m;
        m.name = dn;
        m.kind = "derived";
        m.base = name;
        m.backbone = base->backbone;
        m.loss = base->loss;
        m.checkpoint = base->checkpoint;
        m.input_size = base->input_size;
        m.notes = formula(kind, opt.sue, k, base->kind == "pfe_mls");
        m.dim = std::max<int64_t>(1, base->dim);
        m.retrieval = base->retrieval;
        m.q_u = derived_uncertainty(kind, ranking, run.dataset.utm_db, opt.sue);
        added.push_back(std::move(m));
      } catch (const StunError& e) {
        if (insist) throw StunError("'" + dn + "': " + e.what());
        notes.push_back("'" + dn + "' not derived: " + e.what());
      }
    }
  }
  if (opt.verified) {
    for (const VerificationRecord& v : run.verification) {
      const MethodRecord* base = run.find_method(v.method);
      if (!base) continue;  // validate_run refuses such a run
      for (int i = 0; i < 2; ++i) {
        MethodRecord m = i == 0 ? inliers_method(*base, v) : rerank_method(*base, v);
        if (run.find_method(m.name)) {
          notes.push_back("'" + m.name +
                          "' not derived: the run already stores a method of that name");
          continue;
        }
        added.push_back(std::move(m));
      }
    }
  }
  for (auto& m : added) run.methods.push_back(std::move(m));
  return notes;
}

std::vector<double> query_uncertainty(const MethodRecord& m, Reduction r) {
  if (m.is_derived()) return m.q_u;
  if (m.q_sigma_sq.cols == 0) return {};
  return scalar_uncertainty(m.q_sigma_sq, r);
}

}  // namespace stun
