// Reference parity: an independent, deliberately naive implementation of the
// evaluation protocol, written from the definitions of docs/metrics.md only
// (never from core/eval/*.cpp), compared with the engine's public API on
// seeded random inputs. Every number must agree to 1e-6 absolute; indices
// (predictions, positives, bin members) must agree exactly.
//
// The reference is brute force in double precision:
//   - positives: every (query, db) pair, sqrt(dx^2 + dy^2) <= r;
//   - kNN: every (query, db) pair, squared L2 in double on the float inputs,
//     full sort by (distance, index);
//   - metrics, bins, calibration, cleaning and HS literally as the spec reads.
//
// Readings taken where the spec leaves room (see also the report):
//   - linspace(a, b, n) is numpy's: a + i * ((b - a) / (n - 1)), the last value
//     set to b exactly ("inclusive").
//   - Zoomed bins: "parent" stays the initial linspace(s_min, s_max, M) for
//     every k; N in floor(0.001 * N) is the number of binned queries.
//   - Value-based confidence: min u / max u over the evaluated queries (the
//     same s_min / s_max as the binning), left-out queries included.
//   - Equal-mass bins: sorted by (u, query index); bin i holds ranks
//     [floor(i*N/B), floor((i+1)*N/B)), B = M - 1; edges[i] = u at rank
//     floor(i*N/B), edges[B] = max u.
//   - kNN dists are float32 by contract: compared with 1e-6 absolute, or one
//     float rounding (1.2e-7 relative) of the exact double when larger.
//   - Ranked AP: ties in d1 broken by lower query index; 0 with no correct
//     query. (Rows with tied d1 do not compare ranked AP: the spec leaves it.)
//   - AP@n with repeated predictions: a repeat contributes nothing and is not
//     counted in hits_i either.
//   - HS: grey from colour evaluated as written, in double:
//     0.2125 * (R / 255) + 0.7154 * (G / 255) + 0.0721 * (B / 255), then
//     floor(255 * grey). (Exact rational arithmetic would put e.g. R=G=B=25
//     in bin 25, this puts it in 24; the spec does not say which.) The
//     cumulative is the spec's procedure in double: counts / total, then a
//     running sum, compared with p (an exact comparison on counts differs
//     when the cumulative count is exactly p * total).
//   - Cleaning: trapezoidal AUSC/AUSE over fractions 0 .. (steps-1)/steps, as
//     core/eval/cleaning.h documents.

#include <QtTest>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <numeric>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "core/eval/binning.h"
#include "core/eval/calibration.h"
#include "core/eval/cleaning.h"
#include "core/eval/evaluation.h"
#include "core/eval/histogram_spread.h"
#include "core/eval/knn.h"
#include "core/eval/positives.h"
#include "core/eval/recognition.h"
#include "core/eval/uncertainty.h"
#include "core/util/matrix.h"

namespace {

constexpr double kTol = 1e-6;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
using Idx = int64_t;

// ===========================================================================
// The reference implementation (namespace ref). Nothing here calls the engine.
// ===========================================================================
namespace ref {

using PosList = std::vector<std::vector<Idx>>;  // P[q], ascending

// numpy.linspace(a, b, n), endpoint included exactly.
std::vector<double> linspace(double a, double b, int n) {
  std::vector<double> v(static_cast<size_t>(n), a);
  if (n <= 1) return v;
  const double step = (b - a) / double(n - 1);
  for (int i = 0; i < n; ++i) v[size_t(i)] = a + double(i) * step;
  v[size_t(n - 1)] = b;
  return v;
}

PosList positives(const stun::MatrixD& utm_db, const stun::MatrixD& utm_q, double r) {
  PosList P(size_t(utm_q.rows));
  for (Idx q = 0; q < utm_q.rows; ++q)
    for (Idx d = 0; d < utm_db.rows; ++d) {
      const double dx = utm_q(q, 0) - utm_db(d, 0);
      const double dy = utm_q(q, 1) - utm_db(d, 1);
      if (std::sqrt(dx * dx + dy * dy) <= r) P[size_t(q)].push_back(d);
    }
  return P;
}

bool in_p(const PosList& P, Idx q, Idx d) {
  const auto& v = P[size_t(q)];
  return std::binary_search(v.begin(), v.end(), d);
}

std::vector<Idx> evaluated(const PosList& P) {
  std::vector<Idx> out;
  for (size_t q = 0; q < P.size(); ++q)
    if (!P[q].empty()) out.push_back(Idx(q));
  return out;
}

struct Knn {
  int64_t k = 0;
  std::vector<std::vector<Idx>> preds;
  std::vector<std::vector<double>> dists;
};

Knn knn(const stun::MatrixF& db, const stun::MatrixF& qs, int64_t k) {
  Knn out;
  out.k = std::min<int64_t>(k, db.rows);
  out.preds.resize(size_t(qs.rows));
  out.dists.resize(size_t(qs.rows));
  std::vector<std::pair<double, Idx>> all(size_t(db.rows));
  for (Idx q = 0; q < qs.rows; ++q) {
    for (Idx i = 0; i < db.rows; ++i) {
      double s = 0.0;
      for (Idx d = 0; d < qs.cols; ++d) {
        const double t = double(qs(q, d)) - double(db(i, d));
        s += t * t;
      }
      all[size_t(i)] = {s, i};
    }
    std::sort(all.begin(), all.end());  // (distance, index) lexicographic
    for (int64_t j = 0; j < out.k; ++j) {
      out.preds[size_t(q)].push_back(all[size_t(j)].second);
      out.dists[size_t(q)].push_back(all[size_t(j)].first);
    }
  }
  return out;
}

bool top1(const stun::Retrieval& R, const PosList& P, Idx q) { return in_p(P, q, R.preds(q, 0)); }

double recall_at(const stun::Retrieval& R, const PosList& P, const std::vector<Idx>& qs, int n) {
  if (qs.empty()) return kNaN;
  int64_t hit = 0;
  for (Idx q : qs)
    for (int i = 0; i < n; ++i)
      if (in_p(P, q, R.preds(q, i))) {
        ++hit;
        break;
      }
  return double(hit) / double(qs.size());
}

double ap_at(const stun::Retrieval& R, const PosList& P, Idx q, int n) {
  const double denom = double(std::min<size_t>(P[size_t(q)].size(), size_t(n)));
  int64_t hits = 0;
  double s = 0.0;
  for (int i = 0; i < n; ++i) {
    const Idx p = R.preds(q, i);
    bool repeat = false;
    for (int j = 0; j < i; ++j)
      if (R.preds(q, j) == p) repeat = true;
    if (!repeat && in_p(P, q, p)) {
      ++hits;
      s += double(hits) / double(i + 1);
    }
  }
  return denom > 0 ? s / denom : 0.0;
}

double map_at(const stun::Retrieval& R, const PosList& P, const std::vector<Idx>& qs, int n) {
  if (qs.empty()) return kNaN;
  double s = 0.0;
  for (Idx q : qs) s += ap_at(R, P, q, n);
  return s / double(qs.size());
}

struct Pr {
  std::vector<double> thresholds, recall, precision;
  double ap = 0.0;
};

Pr threshold_pr(const stun::Retrieval& R, const PosList& P, const std::vector<Idx>& qs,
                int T = 100) {
  Pr out;
  if (qs.empty()) return out;
  std::vector<double> d1;
  std::vector<bool> c;
  for (Idx q : qs) {
    d1.push_back(double(R.dists(q, 0)));
    c.push_back(top1(R, P, q));
  }
  const double lo = *std::min_element(d1.begin(), d1.end());
  const double hi = *std::max_element(d1.begin(), d1.end());
  for (double t : linspace(lo, hi, T)) {
    int64_t tp = 0, fp = 0, fn = 0;
    for (size_t i = 0; i < d1.size(); ++i) {
      const bool acc = d1[i] < t;
      if (acc && c[i]) ++tp;
      if (acc && !c[i]) ++fp;
      if (!acc && c[i]) ++fn;
    }
    if (tp + fn == 0 || tp + fp == 0) continue;
    out.thresholds.push_back(t);
    out.recall.push_back(double(tp) / double(tp + fn));
    out.precision.push_back(double(tp) / double(tp + fp));
  }
  for (size_t j = 0; j + 1 < out.recall.size(); ++j)
    out.ap += out.precision[j] * (out.recall[j + 1] - out.recall[j]);
  return out;
}

double ranked_ap(const stun::Retrieval& R, const PosList& P, const std::vector<Idx>& qs) {
  std::vector<Idx> order = qs;
  std::sort(order.begin(), order.end(), [&](Idx a, Idx b) {
    const double da = R.dists(a, 0), db = R.dists(b, 0);
    return da < db || (da == db && a < b);
  });
  int64_t correct = 0;
  double s = 0.0;
  for (size_t i = 0; i < order.size(); ++i)
    if (top1(R, P, order[i])) {
      ++correct;
      s += double(correct) / double(i + 1);
    }
  return correct ? s / double(correct) : 0.0;
}

double metric(const stun::MetricSpec& m, const stun::Retrieval& R, const PosList& P,
              const std::vector<Idx>& qs) {
  switch (m.kind) {
    case stun::MetricSpec::Kind::Recall:
      return recall_at(R, P, qs, m.n);
    case stun::MetricSpec::Kind::Map:
      return map_at(R, P, qs, m.n);
    case stun::MetricSpec::Kind::Ap:
      return qs.empty() ? kNaN : threshold_pr(R, P, qs, 100).ap;
  }
  return kNaN;
}

std::vector<stun::MetricSpec> standard(const std::vector<int>& nv) {
  std::vector<stun::MetricSpec> out;
  for (int n : nv) out.push_back({stun::MetricSpec::Kind::Recall, n});
  for (int n : nv) out.push_back({stun::MetricSpec::Kind::Map, n});
  out.push_back({stun::MetricSpec::Kind::Ap, 1});
  return out;
}

std::vector<double> scalar_u(const stun::MatrixF& s, stun::Reduction red) {
  std::vector<double> u(size_t(s.rows));
  for (Idx q = 0; q < s.rows; ++q) {
    double acc = 0.0;
    for (Idx d = 0; d < s.cols; ++d) {
      const double v = double(s(q, d));
      switch (red) {
        case stun::Reduction::MeanSigmaSq:
          acc += v;
          break;
        case stun::Reduction::MeanSigma:
          acc += std::sqrt(v);
          break;
        case stun::Reduction::MeanLogSigmaSq:
          acc += std::log(v);
          break;
        case stun::Reduction::HarmonicMean:
          acc += 1.0 / v;
          break;
      }
    }
    u[size_t(q)] =
        red == stun::Reduction::HarmonicMean ? double(s.cols) / acc : acc / double(s.cols);
  }
  return u;
}

double pair_u(const stun::MatrixF& sq, const stun::MatrixF& sdb, const stun::Retrieval& R, Idx q,
              Idx rank) {
  const Idx d = R.preds(q, rank);
  double acc = 0.0;
  for (Idx j = 0; j < sq.cols; ++j) acc += double(sq(q, j)) + double(sdb(d, j));
  return acc / double(sq.cols);
}

struct Bins {
  stun::BinningKind kind = stun::BinningKind::Zoomed;
  std::vector<double> edges;
  std::vector<std::vector<Idx>> members;  // ascending query index within a bin
  std::vector<double> conf;
  int k = 0;
  int64_t left_out = 0;
};

std::vector<double> rank_conf(int M) {
  std::vector<double> c;
  for (int i = 0; i <= M - 2; ++i) c.push_back(double(M - 1 - i) / double(M - 1));
  return c;
}

Bins zoomed(const std::vector<double>& u, const std::vector<Idx>& qs, int M) {
  Bins b;
  b.kind = stun::BinningKind::Zoomed;
  b.conf = rank_conf(M);
  const int64_t N = int64_t(qs.size());
  double smin = u[size_t(qs[0])], smax = u[size_t(qs[0])];
  for (Idx q : qs) {
    smin = std::min(smin, u[size_t(q)]);
    smax = std::max(smax, u[size_t(q)]);
  }
  const std::vector<double> parent = linspace(smin, smax, M);
  const int64_t limit = N / 1000;  // floor(0.001 * N)
  for (int k = 0;; ++k) {
    const std::vector<double> e = linspace(parent[0], parent[size_t(M - 1 - k)], M);
    std::vector<std::vector<Idx>> members(size_t(M - 1));
    int64_t left = 0;
    for (Idx q : qs) {
      const double x = u[size_t(q)];
      int bin = -1;
      for (int i = 0; i <= M - 3; ++i)
        if (e[size_t(i)] <= x && x < e[size_t(i + 1)]) {
          bin = i;
          break;
        }
      if (bin < 0 && e[size_t(M - 2)] <= x && x <= e[size_t(M - 1)]) bin = M - 2;
      if (bin < 0) {
        if (x > e[size_t(M - 1)])
          ++left;
        else
          qFatal("reference: query in no bin and not above the top edge");
        continue;
      }
      members[size_t(bin)].push_back(q);
    }
    if (int64_t(members[size_t(M - 2)].size()) > limit || k == M - 2) {
      b.edges = e;
      b.members = members;
      b.k = k;
      b.left_out = left;
      break;
    }
  }
  return b;
}

Bins equal_mass(const std::vector<double>& u, const std::vector<Idx>& qs, int M) {
  Bins b;
  b.kind = stun::BinningKind::EqualMass;
  b.conf = rank_conf(M);
  const int64_t N = int64_t(qs.size());
  const int64_t B = M - 1;
  std::vector<Idx> order = qs;
  std::sort(order.begin(), order.end(), [&](Idx a, Idx c) {
    return u[size_t(a)] < u[size_t(c)] || (u[size_t(a)] == u[size_t(c)] && a < c);
  });
  b.members.resize(size_t(B));
  for (int64_t i = 0; i < B; ++i) {
    const int64_t lo = i * N / B, hi = (i + 1) * N / B;
    for (int64_t j = lo; j < hi; ++j) b.members[size_t(i)].push_back(order[size_t(j)]);
    std::sort(b.members[size_t(i)].begin(), b.members[size_t(i)].end());
    b.edges.push_back(u[size_t(order[size_t(std::min(lo, N - 1))])]);
  }
  b.edges.push_back(u[size_t(order[size_t(N - 1)])]);
  return b;
}

std::vector<double> value_conf(const Bins& b, const std::vector<double>& u,
                               const std::vector<Idx>& qs) {
  double lo = u[size_t(qs[0])], hi = u[size_t(qs[0])];
  for (Idx q : qs) {
    lo = std::min(lo, u[size_t(q)]);
    hi = std::max(hi, u[size_t(q)]);
  }
  std::vector<double> out;
  for (const auto& m : b.members) {
    if (m.empty()) {
      out.push_back(kNaN);
      continue;
    }
    double s = 0.0;
    for (Idx q : m) s += 1.0 - (u[size_t(q)] - lo) / (hi - lo);
    out.push_back(s / double(m.size()));
  }
  return out;
}

struct Cal {
  stun::MetricSpec metric;
  std::vector<double> per_bin, target;
  double ece = 0.0, mce = 0.0;
};

Cal calibrate(const stun::MetricSpec& m, const Bins& b, const stun::Retrieval& R, const PosList& P,
              int64_t N, const std::vector<double>& target) {
  Cal c;
  c.metric = m;
  c.target = target;
  for (size_t i = 0; i < b.members.size(); ++i) {
    if (b.members[i].empty()) {
      c.per_bin.push_back(kNaN);
      continue;
    }
    const double v = metric(m, R, P, b.members[i]);
    c.per_bin.push_back(v);
    const double err = std::fabs(v - target[i]);
    c.ece += double(b.members[i].size()) / double(N) * err;
    c.mce = std::max(c.mce, err);
  }
  return c;
}

struct Clean {
  std::vector<double> fractions, recall1, oracle;
  double improvement = 0.0, ausc = 0.0, ause = 0.0;
};

double trapz(const std::vector<double>& x, const std::vector<double>& y) {
  double s = 0.0;
  for (size_t i = 0; i + 1 < x.size(); ++i) s += (x[i + 1] - x[i]) * (y[i] + y[i + 1]) / 2.0;
  return s;
}

Clean cleaning(const std::vector<double>& u, const std::vector<char>& correct,
               const std::vector<Idx>& qs, int steps) {
  Clean c;
  const int64_t N = int64_t(qs.size());
  std::vector<Idx> order = qs;  // most uncertain first, ties by lower query index
  std::sort(order.begin(), order.end(), [&](Idx a, Idx b) {
    return u[size_t(a)] > u[size_t(b)] || (u[size_t(a)] == u[size_t(b)] && a < b);
  });
  std::vector<Idx> oracle;  // wrong queries first
  for (Idx q : qs)
    if (!correct[size_t(q)]) oracle.push_back(q);
  for (Idx q : qs)
    if (correct[size_t(q)]) oracle.push_back(q);
  for (int i = 0; i < steps; ++i) {
    const int64_t drop = int64_t(i) * N / steps;
    int64_t cm = 0, co = 0;
    for (int64_t j = drop; j < N; ++j) {
      cm += correct[size_t(order[size_t(j)])] ? 1 : 0;
      co += correct[size_t(oracle[size_t(j)])] ? 1 : 0;
    }
    c.fractions.push_back(double(i) / double(steps));
    c.recall1.push_back(double(cm) / double(N - drop));
    c.oracle.push_back(double(co) / double(N - drop));
  }
  c.improvement = c.recall1.back() - c.recall1.front();
  c.ausc = trapz(c.fractions, c.recall1);
  std::vector<double> gap;
  for (size_t i = 0; i < c.recall1.size(); ++i) gap.push_back(c.oracle[i] - c.recall1[i]);
  c.ause = trapz(c.fractions, gap);
  return c;
}

std::array<double, 255> grey_hist(const cv::Mat& img) {
  std::array<double, 255> h{};
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      int v = 0;
      if (img.channels() == 1) {
        v = img.at<uint8_t>(y, x);  // floor(255 * (value / 255)) = value
      } else {
        const uint8_t* p = img.ptr<uint8_t>(y) + size_t(x) * size_t(img.channels());
        const double B = p[0], G = p[1], Rr = p[2];
        // The formula as written, in double: grey on [0, 1], then floor(255 * grey).
        const double grey = 0.2125 * (Rr / 255.0) + 0.7154 * (G / 255.0) + 0.0721 * (B / 255.0);
        v = int(std::floor(255.0 * grey));
      }
      h[size_t(std::min(v, 254))] += 1.0;
    }
  return h;
}

double hs(const std::array<double, 255>& h) {
  double total = 0.0;
  for (double v : h) total += v;
  std::array<double, 255> cum{};  // normalise to sum 1, then a running sum
  double run = 0.0;
  for (int i = 0; i < 255; ++i) {
    run += h[size_t(i)] / total;
    cum[size_t(i)] = run;
  }
  auto first = [&](double p) {
    for (int i = 0; i < 255; ++i)
      if (cum[size_t(i)] >= p) return i;
    return 254;
  };
  return double(first(0.75) - first(0.25)) / 255.0;
}

struct CalSet {
  Bins bins;
  stun::ConfidenceKind confidence = stun::ConfidenceKind::Rank;
  std::vector<Cal> metrics;
};

struct Eval {
  int64_t nq = 0, n = 0, culled = 0;
  std::vector<int> nv;
  std::map<int, double> recall, map;
  Pr pr;
  double ap_ranked = 0.0;
  std::vector<Idx> queries;
  std::vector<char> correct;
  bool has_u = false;
  std::vector<double> u;
  CalSet calibration, equal_mass, value_conf;
  Clean cleaning;
};

CalSet calset(const Bins& b, stun::ConfidenceKind ck, const stun::Retrieval& R, const PosList& P,
              const std::vector<Idx>& qs, const std::vector<double>& u,
              const std::vector<int>& nv) {
  CalSet s;
  s.bins = b;
  s.confidence = ck;
  const std::vector<double> target =
      ck == stun::ConfidenceKind::Rank ? b.conf : value_conf(b, u, qs);
  for (const auto& m : standard(nv))
    s.metrics.push_back(calibrate(m, b, R, P, int64_t(qs.size()), target));
  return s;
}

Eval evaluate(const stun::Retrieval& R, const PosList& P, const stun::MatrixF* sq,
              const stun::EvalOptions& o) {
  Eval e;
  e.nq = R.preds.rows;
  e.queries = evaluated(P);
  e.n = int64_t(e.queries.size());
  e.culled = e.nq - e.n;
  e.nv = o.n_values;
  for (int n : o.n_values) {
    e.recall[n] = recall_at(R, P, e.queries, n);
    e.map[n] = map_at(R, P, e.queries, n);
  }
  e.pr = threshold_pr(R, P, e.queries, o.pr_thresholds);
  e.ap_ranked = ranked_ap(R, P, e.queries);
  e.correct.assign(size_t(e.nq), 0);
  for (Idx q = 0; q < e.nq; ++q) e.correct[size_t(q)] = top1(R, P, q) ? 1 : 0;
  e.has_u = sq && sq->cols > 0;
  if (!e.has_u) return e;
  e.u = scalar_u(*sq, o.reduction);
  const Bins head = o.binning == stun::BinningKind::Zoomed
                        ? zoomed(e.u, e.queries, o.num_edges)
                        : equal_mass(e.u, e.queries, o.num_edges);
  e.calibration = calset(head, o.confidence, R, P, e.queries, e.u, o.n_values);
  e.equal_mass = calset(equal_mass(e.u, e.queries, o.num_edges), stun::ConfidenceKind::Rank, R, P,
                        e.queries, e.u, o.n_values);
  e.value_conf = calset(zoomed(e.u, e.queries, o.num_edges), stun::ConfidenceKind::Value, R, P,
                        e.queries, e.u, o.n_values);
  e.cleaning = cleaning(e.u, e.correct, e.queries, o.cleaning_steps);
  return e;
}

}  // namespace ref

// ===========================================================================
// Comparison helpers
// ===========================================================================

std::string fmt(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string spec_name(const stun::MetricSpec& m) {
  switch (m.kind) {
    case stun::MetricSpec::Kind::Recall:
      return "recall@" + std::to_string(m.n);
    case stun::MetricSpec::Kind::Map:
      return "map@" + std::to_string(m.n);
    case stun::MetricSpec::Kind::Ap:
      return "ap";
  }
  return "?";
}

class Checker {
 public:
  explicit Checker(std::string context) : context_(std::move(context)) {}

  void num(const std::string& what, double eng, double ref, double tol = kTol) {
    ++compared_;
    const bool both_nan = std::isnan(eng) && std::isnan(ref);
    if (both_nan) return;
    if (std::isnan(eng) || std::isnan(ref) || !(std::fabs(eng - ref) <= tol))
      fail(what + ": engine=" + fmt(eng) + " reference=" + fmt(ref) + " diff=" + fmt(eng - ref));
  }
  void eq(const std::string& what, int64_t eng, int64_t ref) {
    ++compared_;
    if (eng != ref)
      fail(what + ": engine=" + std::to_string(eng) + " reference=" + std::to_string(ref));
  }
  void truth(const std::string& what, bool ok) {
    ++compared_;
    if (!ok) fail(what);
  }
  template <class A, class B>
  void nums(const std::string& what, const A& eng, const B& ref, double tol = kTol) {
    eq(what + ".size", int64_t(eng.size()), int64_t(ref.size()));
    for (size_t i = 0; i < std::min(eng.size(), ref.size()); ++i)
      num(what + "[" + std::to_string(i) + "]", double(eng[i]), double(ref[i]), tol);
  }
  template <class A, class B>
  void ints(const std::string& what, const A& eng, const B& ref) {
    eq(what + ".size", int64_t(eng.size()), int64_t(ref.size()));
    for (size_t i = 0; i < std::min(eng.size(), ref.size()); ++i)
      eq(what + "[" + std::to_string(i) + "]", int64_t(eng[i]), int64_t(ref[i]));
  }
  void note(const std::string& s) {
    if (notes_.insert(s).second) qInfo("%s: note: %s", context_.c_str(), s.c_str());
  }
  void fail(const std::string& s) {
    ++failures_;
    if (messages_.size() < 40) messages_.push_back(s);
    std::string cat = s.substr(0, s.find(':'));  // "value_conf.recall@1.target[3]" -> "...target[]"
    std::string clean;
    bool in_index = false;
    for (char ch : cat) {
      if (ch == '[') in_index = true;
      if (!in_index) clean += ch;
      if (ch == ']') {
        in_index = false;
        clean += "[]";
      }
    }
    ++categories_[clean];
  }
  bool ok() const { return failures_ == 0; }
  std::string report() const {
    std::ostringstream os;
    os << context_ << ": " << failures_ << " mismatches out of " << compared_ << " comparisons";
    if (failures_) {
      os << "\n  mismatches by quantity:";
      for (const auto& [k, v] : categories_) os << "\n    " << k << ": " << v;
      os << "\n  first mismatches:";
    }
    for (const auto& m : messages_) os << "\n    " << m;
    if (failures_ > int64_t(messages_.size())) os << "\n    ...";
    return os.str();
  }
  int64_t compared() const { return compared_; }

 private:
  std::string context_;
  int64_t compared_ = 0;
  int64_t failures_ = 0;
  std::vector<std::string> messages_;
  std::map<std::string, int64_t> categories_;
  std::set<std::string> notes_;
};

#define FINISH(checker)                                                                   \
  do {                                                                                    \
    qInfo("%s: %lld comparisons", QTest::currentDataTag() ? QTest::currentDataTag() : "", \
          (long long)(checker).compared());                                               \
    if (!(checker).ok()) qWarning("%s", (checker).report().c_str());                      \
    QVERIFY2((checker).ok(), (checker).report().c_str());                                 \
  } while (0)

void compare_members(Checker& c, const std::string& what,
                     const std::vector<std::vector<int64_t>>& eng,
                     const std::vector<std::vector<Idx>>& ref) {
  c.eq(what + ".num_bins", int64_t(eng.size()), int64_t(ref.size()));
  for (size_t i = 0; i < std::min(eng.size(), ref.size()); ++i) {
    std::vector<int64_t> a = eng[i];
    std::sort(a.begin(), a.end());
    if (a != ref[i]) {
      std::vector<Idx> only_e, only_r;
      std::set_difference(a.begin(), a.end(), ref[i].begin(), ref[i].end(),
                          std::back_inserter(only_e));
      std::set_difference(ref[i].begin(), ref[i].end(), a.begin(), a.end(),
                          std::back_inserter(only_r));
      std::string s = what + "[" + std::to_string(i) + "]: engine holds " +
                      std::to_string(eng[i].size()) + ", reference " +
                      std::to_string(ref[i].size()) + "; only engine:";
      for (size_t j = 0; j < std::min<size_t>(only_e.size(), 5); ++j)
        s += " " + std::to_string(only_e[j]);
      s += "; only reference:";
      for (size_t j = 0; j < std::min<size_t>(only_r.size(), 5); ++j)
        s += " " + std::to_string(only_r[j]);
      c.fail(s);
    } else {
      c.truth("", true);
      if (eng[i] != ref[i])
        c.note(what + ": members hold the same queries, listed in another order");
    }
  }
}

void compare_bins(Checker& c, const std::string& what, const stun::Bins& e, const ref::Bins& r) {
  c.truth(what + ".kind differs", e.kind == r.kind);
  c.nums(what + ".edges", e.edges, r.edges);
  compare_members(c, what + ".members", e.members, r.members);
  c.nums(what + ".confidence", e.confidence, r.conf);
  c.eq(what + ".zoom_k", e.zoom_k, r.k);
  c.eq(what + ".left_out", e.left_out, r.left_out);
  c.eq(what + ".num_bins()", e.num_bins(), int64_t(r.members.size()));
  std::vector<int64_t> counts;
  for (const auto& m : r.members) counts.push_back(int64_t(m.size()));
  c.ints(what + ".counts()", e.counts(), counts);
}

stun::Bins to_engine_bins(const ref::Bins& r) {
  stun::Bins b;
  b.kind = r.kind;
  b.edges = r.edges;
  b.members = r.members;
  b.confidence = r.conf;
  b.zoom_k = r.k;
  b.left_out = r.left_out;
  return b;
}

void compare_cal(Checker& c, const std::string& what, const stun::Calibration& e,
                 const ref::Cal& r) {
  c.truth(what + ".metric is " + spec_name(e.metric) + ", expected " + spec_name(r.metric),
          e.metric == r.metric);
  c.nums(what + ".per_bin", e.per_bin, r.per_bin);
  c.nums(what + ".target", e.target, r.target);
  c.num(what + ".ece", e.ece, r.ece);
  c.num(what + ".mce", e.mce, r.mce);
}

void compare_calset(Checker& c, const std::string& what, const stun::CalibrationSet& e,
                    const ref::CalSet& r) {
  compare_bins(c, what + ".bins", e.bins, r.bins);
  c.truth(what + ".confidence kind differs", e.confidence == r.confidence);
  c.eq(what + ".metrics.size", int64_t(e.metrics.size()), int64_t(r.metrics.size()));
  for (size_t i = 0; i < std::min(e.metrics.size(), r.metrics.size()); ++i)
    compare_cal(c, what + "." + spec_name(r.metrics[i].metric), e.metrics[i], r.metrics[i]);
}

void compare_clean(Checker& c, const std::string& what, const stun::CleaningCurve& e,
                   const ref::Clean& r) {
  c.nums(what + ".fractions", e.fractions, r.fractions);
  c.nums(what + ".recall1", e.recall1, r.recall1);
  c.nums(what + ".oracle", e.oracle, r.oracle);
  c.num(what + ".improvement", e.improvement, r.improvement);
  c.num(what + ".ausc", e.ausc, r.ausc);
  c.num(what + ".ause", e.ause, r.ause);
}

void compare_pr(Checker& c, const std::string& what, const stun::PrCurve& e, const ref::Pr& r) {
  c.nums(what + ".thresholds", e.thresholds, r.thresholds);
  c.nums(what + ".recall", e.recall, r.recall);
  c.nums(what + ".precision", e.precision, r.precision);
  c.num(what + ".ap", e.ap, r.ap);
}

stun::Positives to_engine_positives(const ref::PosList& P) {
  stun::Positives p;
  p.offsets.assign(1, 0);
  for (const auto& v : P) {
    p.indices.insert(p.indices.end(), v.begin(), v.end());
    p.offsets.push_back(int64_t(p.indices.size()));
  }
  return p;
}

stun::Retrieval to_engine_retrieval(const ref::Knn& k) {
  stun::Retrieval r;
  r.preds = stun::MatrixI64(int64_t(k.preds.size()), k.k);
  r.dists = stun::MatrixF(int64_t(k.preds.size()), k.k);
  for (size_t q = 0; q < k.preds.size(); ++q)
    for (int64_t j = 0; j < k.k; ++j) {
      r.preds(int64_t(q), j) = k.preds[q][size_t(j)];
      r.dists(int64_t(q), j) = float(k.dists[q][size_t(j)]);
    }
  return r;
}

// ===========================================================================
// Random cases
// ===========================================================================

enum class VarDist { Uniform, LogNormal, LogNormalWide, Pareto08, Pareto15, Gamma, Grid };

struct CaseSpec {
  std::string name;
  uint32_t seed = 1;
  int64_t ndb = 500, nq = 200, d = 16;
  int ds_mode = 2;  // 0: Ds = 0, 1: Ds = 1, 2: Ds = D
  VarDist var = VarDist::Uniform;
  double radius = 10.0;
  double noise_scale = 1.8;  // query embedding noise grows to this with the uncertainty rank
  bool integer_utm = false;
  double dup_db = 0.0;
  bool normalise = true;
  int k = 10;
  std::vector<int> n_values{1, 5, 10};
  int num_edges = 11;
  stun::Reduction reduction = stun::Reduction::MeanSigmaSq;
  stun::BinningKind binning = stun::BinningKind::Zoomed;
  stun::ConfidenceKind confidence = stun::ConfidenceKind::Rank;
  int steps = 10;
};

const std::vector<CaseSpec>& case_specs() {
  static const std::vector<CaseSpec> specs = [] {
    std::vector<CaseSpec> v;
    auto mk = [&](const char* name, uint32_t seed, int64_t ndb, int64_t nq,
                  int64_t d) -> CaseSpec& {
      CaseSpec s;
      s.name = name;
      s.seed = seed;
      s.ndb = ndb;
      s.nq = nq;
      s.d = d;
      v.push_back(s);
      return v.back();
    };
    mk("uniform_d32_r10", 101, 800, 400, 32).var = VarDist::Uniform;
    {
      auto& c = mk("lognormal_d64_r25", 202, 2000, 800, 64);
      c.var = VarDist::LogNormal;
      c.radius = 25.0;
      c.noise_scale = 4.0;
    }
    {
      auto& c = mk("pareto15_d16_m6", 303, 1200, 600, 16);
      c.var = VarDist::Pareto15;
      c.num_edges = 6;
    }
    {
      auto& c = mk("pareto08_zoom_d8_m21", 404, 1500, 3000, 8);
      c.var = VarDist::Pareto08;
      c.num_edges = 21;
    }
    {
      auto& c = mk("lognormal_wide_zoom_d24_m11", 505, 1000, 2500, 24);
      c.var = VarDist::LogNormalWide;
      c.radius = 15.0;
    }
    {
      auto& c = mk("duplicated_u_dupdb_d8", 606, 500, 2200, 8);
      c.var = VarDist::Grid;
      c.dup_db = 0.1;
    }
    {
      auto& c = mk("btl_ds1_gamma_r25", 707, 300, 100, 8);
      c.ds_mode = 1;
      c.var = VarDist::Gamma;
      c.radius = 25.0;
    }
    mk("deterministic_ds0", 808, 600, 300, 16).ds_mode = 0;
    {
      auto& c = mk("integer_utm_r5_dupdb", 909, 700, 350, 12);
      c.integer_utm = true;
      c.radius = 5.0;
      c.dup_db = 0.15;
      c.var = VarDist::Pareto15;
    }
    {
      auto& c = mk("mean_sigma_equal_mass_headline", 1010, 900, 500, 20);
      c.var = VarDist::LogNormal;
      c.reduction = stun::Reduction::MeanSigma;
      c.binning = stun::BinningKind::EqualMass;
    }
    {
      auto& c = mk("log_sigma_value_conf_m21", 1111, 1000, 700, 40);
      c.var = VarDist::Pareto08;
      c.reduction = stun::Reduction::MeanLogSigmaSq;
      c.confidence = stun::ConfidenceKind::Value;
      c.num_edges = 21;
    }
    {
      auto& c = mk("harmonic_raw_k25_steps20_m6", 1212, 1300, 450, 48);
      c.normalise = false;
      c.k = 25;
      c.n_values = {1, 5, 10, 25};
      c.reduction = stun::Reduction::HarmonicMean;
      c.steps = 20;
      c.num_edges = 6;
    }
    return v;
  }();
  return specs;
}

double draw_var(VarDist v, std::mt19937& g) {
  std::uniform_real_distribution<double> U(1e-9, 1.0);
  switch (v) {
    case VarDist::Uniform:
      return std::uniform_real_distribution<double>(0.01, 1.0)(g);
    case VarDist::LogNormal:
      return std::lognormal_distribution<double>(0.0, 2.0)(g);
    case VarDist::LogNormalWide:
      return std::lognormal_distribution<double>(0.0, 3.0)(g);
    case VarDist::Pareto08:
      return 0.01 * std::pow(U(g), -1.0 / 0.8);
    case VarDist::Pareto15:
      return 0.01 * std::pow(U(g), -1.0 / 1.5);
    case VarDist::Gamma:
      return std::gamma_distribution<double>(0.5, 1.0)(g) + 1e-4;
    case VarDist::Grid: {
      // Skewed over 21 levels 0.5, 1.0, ..., 10.5: most small, the top rare.
      int level = 0;
      while (level < 20 && std::uniform_real_distribution<double>(0, 1)(g) < 0.6) ++level;
      return 0.5 * double(level + 1);
    }
  }
  return 1.0;
}

struct CaseData {
  CaseSpec spec;
  stun::MatrixF db, q, sq_q, sq_db;
  stun::MatrixD utm_db, utm_q;
  ref::PosList P;
  stun::Positives pos;
  ref::Knn knn;
  stun::Retrieval R;
  std::vector<Idx> queries;
  std::vector<double> u;  // default reduction (or a synthetic one when Ds = 0)
  std::vector<char> correct;
};

std::unique_ptr<CaseData> make_case(const CaseSpec& s) {
  auto c = std::make_unique<CaseData>();
  c->spec = s;
  std::mt19937 g(s.seed);
  std::normal_distribution<double> N01(0.0, 1.0);
  std::uniform_real_distribution<double> U01(0.0, 1.0);
  const double area = s.integer_utm ? 300.0 : 3000.0;
  const double spread = s.integer_utm ? 6.0 : 12.0;
  const int64_t C = std::max<int64_t>(3, s.ndb / 40);
  std::vector<std::array<double, 2>> centre(static_cast<size_t>(C));
  for (auto& ce : centre) ce = {U01(g) * area, U01(g) * area};
  auto place = [&](double x) { return s.integer_utm ? std::round(x) : x; };

  c->utm_db = stun::MatrixD(s.ndb, 2);
  std::vector<int64_t> db_cluster(size_t(s.ndb));
  for (int64_t i = 0; i < s.ndb; ++i) {
    const int64_t k = int64_t(g() % uint32_t(C));
    db_cluster[size_t(i)] = k;
    c->utm_db(i, 0) = place(centre[size_t(k)][0] + spread * N01(g));
    c->utm_db(i, 1) = place(centre[size_t(k)][1] + spread * N01(g));
  }
  c->utm_q = stun::MatrixD(s.nq, 2);
  std::vector<int64_t> q_cluster(size_t(s.nq));
  for (int64_t i = 0; i < s.nq; ++i) {
    const int64_t k = int64_t(g() % uint32_t(C));
    q_cluster[size_t(i)] = k;
    if (U01(g) < 0.8) {
      c->utm_q(i, 0) = place(centre[size_t(k)][0] + 1.3 * spread * N01(g));
      c->utm_q(i, 1) = place(centre[size_t(k)][1] + 1.3 * spread * N01(g));
    } else {  // anywhere: mostly without positives
      c->utm_q(i, 0) = place(U01(g) * area);
      c->utm_q(i, 1) = place(U01(g) * area);
    }
  }
  c->P = ref::positives(c->utm_db, c->utm_q, s.radius);
  c->pos = to_engine_positives(c->P);
  c->queries = ref::evaluated(c->P);

  // Per-query scalar variance level; embeddings get noise growing with its rank.
  std::vector<double> level(size_t(s.nq));
  for (auto& l : level) l = draw_var(s.var, g);
  if (s.var == VarDist::Grid && c->queries.size() >= 2) {  // both extremes among the evaluated
    level[size_t(c->queries.front())] = 0.5;
    level[size_t(c->queries.back())] = 10.5;
  }
  std::vector<Idx> order(size_t(s.nq));
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](Idx a, Idx b) { return level[size_t(a)] < level[size_t(b)]; });
  std::vector<double> noise(size_t(s.nq));
  for (size_t r = 0; r < order.size(); ++r)
    noise[size_t(order[r])] = 0.05 + s.noise_scale * double(r) / double(s.nq);

  const int64_t D = s.d;
  std::vector<std::vector<double>> base(static_cast<size_t>(C), std::vector<double>(size_t(D)));
  std::vector<std::vector<double>> W(static_cast<size_t>(C), std::vector<double>(size_t(2 * D)));
  for (auto& b : base)
    for (auto& x : b) x = N01(g);
  for (auto& w : W)
    for (auto& x : w) x = N01(g);
  auto embed = [&](int64_t k, double x, double y, double sigma, float* out) {
    std::vector<double> e(static_cast<size_t>(D));
    const double dx = (x - centre[size_t(k)][0]) / spread, dy = (y - centre[size_t(k)][1]) / spread;
    double norm = 0.0;
    for (int64_t j = 0; j < D; ++j) {
      e[size_t(j)] =
          base[size_t(k)][size_t(j)] +
          0.7 * (W[size_t(k)][size_t(2 * j)] * dx + W[size_t(k)][size_t(2 * j + 1)] * dy) +
          sigma * N01(g);
      norm += e[size_t(j)] * e[size_t(j)];
    }
    norm = std::sqrt(norm);
    for (int64_t j = 0; j < D; ++j)
      out[j] = float(s.normalise ? e[size_t(j)] / norm : e[size_t(j)]);
  };
  c->db = stun::MatrixF(s.ndb, D);
  for (int64_t i = 0; i < s.ndb; ++i)
    embed(db_cluster[size_t(i)], c->utm_db(i, 0), c->utm_db(i, 1), 0.15, c->db.row(i));
  if (s.dup_db > 0) {  // exact duplicate rows: ties in kNN, broken by lower index
    for (int64_t i = 0; i < s.ndb; ++i)
      if (U01(g) < s.dup_db) {
        const int64_t j = int64_t(g() % uint32_t(s.ndb));
        std::copy(c->db.row(j), c->db.row(j) + D, c->db.row(i));
      }
  }
  c->q = stun::MatrixF(s.nq, D);
  for (int64_t i = 0; i < s.nq; ++i)
    embed(q_cluster[size_t(i)], c->utm_q(i, 0), c->utm_q(i, 1), noise[size_t(i)], c->q.row(i));

  const int64_t Ds = s.ds_mode == 0 ? 0 : s.ds_mode == 1 ? 1 : D;
  c->sq_q = stun::MatrixF(s.nq, Ds);
  for (int64_t i = 0; i < s.nq; ++i)
    for (int64_t j = 0; j < Ds; ++j)
      c->sq_q(i, j) = (s.var == VarDist::Grid || Ds == 1)
                          ? float(level[size_t(i)])
                          : float(level[size_t(i)] * std::exp(0.3 * N01(g)));
  c->sq_db = stun::MatrixF(s.ndb, Ds);
  for (auto& x : c->sq_db.data) x = float(0.01 + U01(g));

  c->knn = ref::knn(c->db, c->q, s.k);
  c->R = to_engine_retrieval(c->knn);
  if (Ds > 0) {
    c->u = ref::scalar_u(c->sq_q, stun::Reduction::MeanSigmaSq);
  } else {
    c->u.resize(size_t(s.nq));
    for (auto& x : c->u) x = std::lognormal_distribution<double>(0.0, 1.0)(g);
  }
  c->correct.assign(size_t(s.nq), 0);
  for (Idx q = 0; q < s.nq; ++q) c->correct[size_t(q)] = ref::top1(c->R, c->P, q) ? 1 : 0;

  int64_t npos = 0, maxpos = 0;
  for (Idx q : c->queries) {
    npos += int64_t(c->P[size_t(q)].size());
    maxpos = std::max<int64_t>(maxpos, int64_t(c->P[size_t(q)].size()));
  }
  const ref::Bins zb = ref::zoomed(c->u, c->queries, s.num_edges);
  qInfo(
      "case %s: Ndb=%lld Nq=%lld D=%lld Ds=%lld N=%zu culled=%lld mean|P|=%.1f max|P|=%lld "
      "ref r@1=%.3f zoom_k=%d left_out=%lld",
      s.name.c_str(), (long long)s.ndb, (long long)s.nq, (long long)D, (long long)Ds,
      c->queries.size(), (long long)(s.nq - int64_t(c->queries.size())),
      double(npos) / double(c->queries.size()), (long long)maxpos,
      ref::recall_at(c->R, c->P, c->queries, 1), zb.k, (long long)zb.left_out);
  return c;
}

const CaseData& get_case(int id) {
  static std::map<int, std::unique_ptr<CaseData>> cache;
  auto it = cache.find(id);
  if (it == cache.end()) it = cache.emplace(id, make_case(case_specs()[size_t(id)])).first;
  return *it->second;
}

void add_case_rows() {
  QTest::addColumn<int>("id");
  for (size_t i = 0; i < case_specs().size(); ++i)
    QTest::newRow(case_specs()[i].name.c_str()) << int(i);
}

std::vector<Idx> random_subset(const std::vector<Idx>& qs, double frac, uint32_t seed) {
  std::mt19937 g(seed);
  std::vector<Idx> out;
  for (Idx q : qs)
    if (std::uniform_real_distribution<double>(0, 1)(g) < frac) out.push_back(q);
  if (out.empty()) out.push_back(qs.front());
  return out;
}

const stun::Reduction kReductions[] = {stun::Reduction::MeanSigmaSq, stun::Reduction::MeanSigma,
                                       stun::Reduction::MeanLogSigmaSq,
                                       stun::Reduction::HarmonicMean};
const char* red_name(stun::Reduction r) {
  switch (r) {
    case stun::Reduction::MeanSigmaSq:
      return "mean_sigma_sq";
    case stun::Reduction::MeanSigma:
      return "mean_sigma";
    case stun::Reduction::MeanLogSigmaSq:
      return "mean_log_sigma_sq";
    case stun::Reduction::HarmonicMean:
      return "harmonic";
  }
  return "?";
}

}  // namespace

// ===========================================================================
// Tests
// ===========================================================================

class ReferenceParityTest : public QObject {
  Q_OBJECT

 private slots:
  // The reference alone: properties the spec states, and that the random
  // cases exercise what they are meant to (culling, zooming, ties).
  void referenceSelfCheck_data() { add_case_rows(); }
  void referenceSelfCheck() {
    QFETCH(int, id);
    const CaseData& c = get_case(id);
    const auto& qs = c.queries;
    QVERIFY(!qs.empty());
    QVERIFY2(int64_t(qs.size()) < c.spec.nq, "some queries must be culled");
    QCOMPARE(ref::map_at(c.R, c.P, qs, 1),
             ref::recall_at(c.R, c.P, qs, 1));  // spec: mAP@1 == recall@1
    const double r1 = ref::recall_at(c.R, c.P, qs, 1);
    QVERIFY2(r1 > 0.05 && r1 < 0.98, "recall@1 should be neither trivial nor zero");
    const ref::Pr pr = ref::threshold_pr(c.R, c.P, qs);
    QVERIFY(pr.ap >= 0.0 && pr.ap <= 1.0);
    for (size_t j = 1; j < pr.recall.size(); ++j) QVERIFY(pr.recall[j] >= pr.recall[j - 1]);
    size_t maxpos = 0;
    for (Idx q : qs) maxpos = std::max(maxpos, c.P[size_t(q)].size());
    QVERIFY2(maxpos >= 10, "some query should have many positives");
    const ref::Bins zb = ref::zoomed(c.u, qs, c.spec.num_edges);
    int64_t binned = zb.left_out;
    for (const auto& m : zb.members) binned += int64_t(m.size());
    QCOMPARE(binned, int64_t(qs.size()));
    if (c.spec.name.find("zoom") != std::string::npos || c.spec.var == VarDist::Grid)
      QVERIFY2(zb.k >= 2,
               ("zoom loop should take several steps, took " + std::to_string(zb.k)).c_str());
    const ref::Clean cl = ref::cleaning(c.u, c.correct, qs, 10);
    QCOMPARE(cl.recall1.front(), r1);
    for (size_t i = 0; i < cl.oracle.size(); ++i) QVERIFY(cl.oracle[i] >= cl.recall1[i] - 1e-12);
  }

  void positives_data() { add_case_rows(); }
  void positives() {
    QFETCH(int, id);
    const CaseData& c = get_case(id);
    Checker ck(c.spec.name + "/positives");
    const stun::Positives e = stun::positives_within_radius(c.utm_db, c.utm_q, c.spec.radius);
    ck.eq("num_queries", e.num_queries(), c.spec.nq);
    ck.ints("offsets", e.offsets, c.pos.offsets);
    if (e.offsets == c.pos.offsets)
      ck.ints("indices", e.indices, c.pos.indices);
    else {
      for (Idx q = 0; q < std::min<Idx>(e.num_queries(), c.spec.nq); ++q)
        if (e.count(q) != Idx(c.P[size_t(q)].size())) {
          const Idx qq = q;
          std::string s = "P[" + std::to_string(qq) +
                          "] count engine=" + std::to_string(e.count(qq)) +
                          " reference=" + std::to_string(c.P[size_t(qq)].size());
          // distances of the differing members, to show a boundary case
          std::set<Idx> a(e.begin(qq), e.end(qq)),
              b(c.P[size_t(qq)].begin(), c.P[size_t(qq)].end());
          for (Idx d : b)
            if (!a.count(d)) {
              const double dx = c.utm_q(qq, 0) - c.utm_db(d, 0),
                           dy = c.utm_q(qq, 1) - c.utm_db(d, 1);
              s += "; missing db " + std::to_string(d) + " at " +
                   fmt(std::sqrt(dx * dx + dy * dy)) + " m";
              break;
            }
          for (Idx d : a)
            if (!b.count(d)) {
              const double dx = c.utm_q(qq, 0) - c.utm_db(d, 0),
                           dy = c.utm_q(qq, 1) - c.utm_db(d, 1);
              s += "; extra db " + std::to_string(d) + " at " + fmt(std::sqrt(dx * dx + dy * dy)) +
                   " m";
              break;
            }
          ck.fail(s);
        }
    }
    ck.ints("evaluated_queries", stun::evaluated_queries(c.pos), c.queries);
    std::mt19937 g(c.spec.seed + 7);
    for (int t = 0; t < 2000; ++t) {
      const Idx q = Idx(g() % uint32_t(c.spec.nq));
      Idx d = Idx(g() % uint32_t(c.spec.ndb));
      if (t % 2 == 0 && !c.P[size_t(q)].empty()) d = c.P[size_t(q)][g() % c.P[size_t(q)].size()];
      ck.truth("contains(" + std::to_string(q) + "," + std::to_string(d) + ")",
               c.pos.contains(q, d) == ref::in_p(c.P, q, d));
    }
    FINISH(ck);
  }

  void knn_data() { add_case_rows(); }
  void knn() {
    QFETCH(int, id);
    const CaseData& c = get_case(id);
    Checker ck(c.spec.name + "/knn");
    stun::KnnOptions plain;
    plain.k = c.spec.k;
    stun::KnnOptions blocked = plain;
    blocked.query_block = 37;
    blocked.db_block = 101;
    for (const auto& [label, opt] :
         {std::make_pair("default", plain), std::make_pair("blocked", blocked)}) {
      const stun::Retrieval e = stun::knn_search(c.db, c.q, opt);
      const std::string w = std::string(label);
      ck.eq(w + ".k()", e.k(), c.knn.k);
      ck.eq(w + ".num_queries()", e.num_queries(), c.spec.nq);
      ck.eq(w + ".dists.cols", e.dists.cols, c.knn.k);
      if (e.k() != c.knn.k || e.num_queries() != c.spec.nq) continue;
      int64_t shown_p = 0;
      for (Idx q = 0; q < c.spec.nq; ++q)
        for (int64_t j = 0; j < c.knn.k; ++j) {
          const double rd = c.knn.dists[size_t(q)][size_t(j)];
          if (e.preds(q, j) != c.knn.preds[size_t(q)][size_t(j)]) {
            if (shown_p++ < 10) {
              const Idx ep = e.preds(q, j);
              double ed = 0.0;
              for (Idx d = 0; d < c.spec.d; ++d) {
                const double t = double(c.q(q, d)) - double(c.db(ep, d));
                ed += t * t;
              }
              ck.fail(w + ".preds[" + std::to_string(q) + "][" + std::to_string(j) +
                      "]: engine=" + std::to_string(ep) + " (exact d=" + fmt(ed) + ") reference=" +
                      std::to_string(c.knn.preds[size_t(q)][size_t(j)]) + " (d=" + fmt(rd) + ")");
            } else {
              ck.fail("more preds");
            }
          } else {
            ck.truth("", true);
          }
          // dists are float32 by contract: 1e-6 absolute, or one float rounding
          // of the exact double for distances beyond ~8.
          const double tol = std::max(kTol, 1.2e-7 * std::fabs(rd));
          ck.num(w + ".dists[" + std::to_string(q) + "][" + std::to_string(j) + "]",
                 double(e.dists(q, j)), rd, tol);
        }
    }
    FINISH(ck);
  }

  void knnSmallDatabase() {
    // K clamped to Ndb; all rows equal so every distance ties.
    Checker ck("knn_small_db");
    std::mt19937 g(77);
    std::normal_distribution<float> n01(0.f, 1.f);
    for (int variant = 0; variant < 3; ++variant) {
      stun::MatrixF db(7, 5), q(20, 5);
      std::vector<float> row(5);
      for (auto& x : row) x = n01(g);
      for (int64_t i = 0; i < 7; ++i)
        for (int64_t j = 0; j < 5; ++j)
          db(i, j) = variant == 0 ? row[size_t(j)] : (i % 3 == 0 ? row[size_t(j)] : n01(g));
      for (auto& x : q.data) x = n01(g);
      if (variant == 2) std::copy(db.row(3), db.row(3) + 5, q.row(0));  // distance 0
      stun::KnnOptions o;
      o.k = 10;
      const stun::Retrieval e = stun::knn_search(db, q, o);
      const ref::Knn r = ref::knn(db, q, 10);
      ck.eq("k", e.k(), r.k);
      if (e.k() != r.k) continue;
      for (Idx i = 0; i < 20; ++i)
        for (int64_t j = 0; j < r.k; ++j) {
          ck.eq("v" + std::to_string(variant) + ".preds", e.preds(i, j),
                r.preds[size_t(i)][size_t(j)]);
          ck.num("v" + std::to_string(variant) + ".dists", e.dists(i, j),
                 r.dists[size_t(i)][size_t(j)]);
        }
    }
    FINISH(ck);
  }

  void recognition_data() { add_case_rows(); }
  void recognition() {
    QFETCH(int, id);
    const CaseData& c = get_case(id);
    Checker ck(c.spec.name + "/recognition");
    const auto& R = c.R;
    const std::vector<std::pair<std::string, std::vector<Idx>>> sets = {
        {"all", c.queries},
        {"subset30", random_subset(c.queries, 0.3, c.spec.seed + 1)},
        {"subset3", random_subset(c.queries, 3.0 / double(c.queries.size()), c.spec.seed + 2)},
        {"one", {c.queries[c.queries.size() / 2]}},
        {"two", {c.queries.front(), c.queries.back()}},
    };
    std::vector<int> ns = {1, 2, 3, 5, c.spec.k};
    for (const auto& [label, qs] : sets) {
      for (int n : ns) {
        ck.num(label + ".recall_at(" + std::to_string(n) + ")", stun::recall_at(R, c.pos, qs, n),
               ref::recall_at(R, c.P, qs, n));
        ck.num(label + ".map_at(" + std::to_string(n) + ")", stun::map_at(R, c.pos, qs, n),
               ref::map_at(R, c.P, qs, n));
      }
      compare_pr(ck, label + ".threshold_pr(100)", stun::threshold_pr(R, c.pos, qs),
                 ref::threshold_pr(R, c.P, qs));
      compare_pr(ck, label + ".threshold_pr(7)", stun::threshold_pr(R, c.pos, qs, 7),
                 ref::threshold_pr(R, c.P, qs, 7));
      ck.num(label + ".ranked_ap", stun::ranked_ap(R, c.pos, qs), ref::ranked_ap(R, c.P, qs));
      for (const auto& m : ref::standard(c.spec.n_values))
        ck.num(label + ".metric_value(" + spec_name(m) + ")", stun::metric_value(m, R, c.pos, qs),
               ref::metric(m, R, c.P, qs));
    }
    for (Idx q : c.queries)
      for (int n : {1, 5, c.spec.k})
        ck.num("average_precision_at(" + std::to_string(q) + "," + std::to_string(n) + ")",
               stun::average_precision_at(R, c.pos, q, n), ref::ap_at(R, c.P, q, n));
    for (Idx q = 0; q < c.spec.nq; ++q)
      ck.truth("top1_correct(" + std::to_string(q) + ")",
               stun::top1_correct(R, c.pos, q) == bool(c.correct[size_t(q)]));
    FINISH(ck);
  }

  void duplicatePredictions() {
    // Retrievals read from a run file may repeat an index; AP@n counts it once.
    Checker ck("duplicate_predictions");
    // Fixed example: P = {2, 5, 7}; preds 2 2 5 9 5 7.
    {
      stun::Retrieval r;
      r.preds = stun::MatrixI64(1, 6);
      r.dists = stun::MatrixF(1, 6);
      const int64_t p[6] = {2, 2, 5, 9, 5, 7};
      for (int j = 0; j < 6; ++j) {
        r.preds(0, j) = p[j];
        r.dists(0, j) = float(j);
      }
      ref::PosList P = {{2, 5, 7}};
      const stun::Positives pe = to_engine_positives(P);
      for (int n = 1; n <= 6; ++n)
        ck.num("fixed AP@" + std::to_string(n), stun::average_precision_at(r, pe, 0, n),
               ref::ap_at(r, P, 0, n));
    }
    std::mt19937 g(4242);
    for (int trial = 0; trial < 20; ++trial) {
      const int64_t nq = 60, ndb = 12, K = 8;
      stun::Retrieval r;
      r.preds = stun::MatrixI64(nq, K);
      r.dists = stun::MatrixF(nq, K);
      ref::PosList P(static_cast<size_t>(nq));
      for (int64_t q = 0; q < nq; ++q) {
        float d = 0.f;
        for (int64_t j = 0; j < K; ++j) {
          r.preds(q, j) = int64_t(g() % uint32_t(ndb / 2));  // many repeats
          d += float(g() % 100) / 100.f;
          r.dists(q, j) = d;
        }
        const int64_t np = 1 + int64_t(g() % 5);
        std::set<Idx> s;
        while (int64_t(s.size()) < np) s.insert(Idx(g() % uint32_t(ndb)));
        P[size_t(q)].assign(s.begin(), s.end());
      }
      const stun::Positives pe = to_engine_positives(P);
      const std::vector<Idx> qs = ref::evaluated(P);
      for (int n = 1; n <= K; ++n) {
        ck.num("recall_at", stun::recall_at(r, pe, qs, n), ref::recall_at(r, P, qs, n));
        ck.num("map_at(" + std::to_string(n) + ")", stun::map_at(r, pe, qs, n),
               ref::map_at(r, P, qs, n));
      }
    }
    FINISH(ck);
  }

  void thresholdPrSynthetic_data() {
    QTest::addColumn<int>("seed");
    QTest::addColumn<int>("nq");
    QTest::addColumn<bool>("quantised");
    QTest::addColumn<double>("p_correct");
    QTest::newRow("continuous_n200") << 1 << 200 << false << 0.6;
    QTest::newRow("continuous_n37_mostly_wrong") << 2 << 37 << false << 0.1;
    QTest::newRow("quantised_n500") << 3 << 500 << true << 0.5;
    QTest::newRow("quantised_n60_all_correct") << 4 << 60 << true << 1.0;
    QTest::newRow("continuous_all_wrong") << 5 << 80 << false << 0.0;
    QTest::newRow("quantised_n1000_mostly_correct") << 6 << 1000 << true << 0.9;
  }
  void thresholdPrSynthetic() {
    QFETCH(int, seed);
    QFETCH(int, nq);
    QFETCH(bool, quantised);
    QFETCH(double, p_correct);
    Checker ck(std::string("threshold_pr/") + QTest::currentDataTag());
    std::mt19937 g(static_cast<uint32_t>(seed));
    std::uniform_real_distribution<double> U(0, 1);
    stun::Retrieval r;
    r.preds = stun::MatrixI64(nq, 1);
    r.dists = stun::MatrixF(nq, 1);
    ref::PosList P(static_cast<size_t>(nq));
    for (int q = 0; q < nq; ++q) {
      P[size_t(q)] = {Idx(q % 7)};
      const bool ok = U(g) < p_correct;
      r.preds(q, 0) = ok ? Idx(q % 7) : Idx(7 + q % 5);
      // correct ones tend to be closer
      const double base = ok ? 0.5 * U(g) + 0.2 : U(g) + 0.4;
      r.dists(q, 0) = quantised ? float(std::round(base * 8.0) / 8.0) : float(base);
    }
    const stun::Positives pe = to_engine_positives(P);
    std::vector<Idx> qs(static_cast<size_t>(nq));
    std::iota(qs.begin(), qs.end(), 0);
    for (int T : {100, 37, 7, 2})
      compare_pr(ck, "threshold_pr(" + std::to_string(T) + ")", stun::threshold_pr(r, pe, qs, T),
                 ref::threshold_pr(r, P, qs, T));
    if (!quantised) ck.num("ranked_ap", stun::ranked_ap(r, pe, qs), ref::ranked_ap(r, P, qs));
    ck.num("recall_at(1)", stun::recall_at(r, pe, qs, 1), ref::recall_at(r, P, qs, 1));
    FINISH(ck);
  }

  void uncertainty_data() { add_case_rows(); }
  void uncertainty() {
    QFETCH(int, id);
    const CaseData& c = get_case(id);
    if (c.sq_q.cols == 0) QSKIP("Ds = 0: no uncertainty");
    Checker ck(c.spec.name + "/uncertainty");
    for (stun::Reduction red : kReductions)
      ck.nums(std::string("scalar_uncertainty(") + red_name(red) + ")",
              stun::scalar_uncertainty(c.sq_q, red), ref::scalar_u(c.sq_q, red));
    ck.nums("scalar_uncertainty(default)", stun::scalar_uncertainty(c.sq_q), c.u);
    for (Idx q = 0; q < std::min<Idx>(c.spec.nq, 100); ++q)
      for (Idx rank : {Idx(0), Idx(2)})
        ck.num("pair_uncertainty(" + std::to_string(q) + "," + std::to_string(rank) + ")",
               stun::pair_uncertainty(c.sq_q, c.sq_db, c.R, q, rank),
               ref::pair_u(c.sq_q, c.sq_db, c.R, q, rank));
    FINISH(ck);
  }

  void binning_data() { add_case_rows(); }
  void binning() {
    QFETCH(int, id);
    const CaseData& c = get_case(id);
    Checker ck(c.spec.name + "/binning");
    for (int M : {6, 11, 21}) {
      const std::string m = "M" + std::to_string(M);
      const ref::Bins rz = ref::zoomed(c.u, c.queries, M);
      const ref::Bins re = ref::equal_mass(c.u, c.queries, M);
      const stun::Bins ez = stun::zoomed_bins(c.u, c.queries, M);
      const stun::Bins ee = stun::equal_mass_bins(c.u, c.queries, M);
      compare_bins(ck, m + ".zoomed", ez, rz);
      compare_bins(ck, m + ".equal_mass", ee, re);
      compare_bins(ck, m + ".make_bins(zoomed)",
                   stun::make_bins(stun::BinningKind::Zoomed, c.u, c.queries, M), rz);
      compare_bins(ck, m + ".make_bins(equal)",
                   stun::make_bins(stun::BinningKind::EqualMass, c.u, c.queries, M), re);
      for (const auto& [lbl, rb] :
           {std::make_pair("zoomed", &rz), std::make_pair("equal_mass", &re)}) {
        std::vector<int64_t> of(size_t(c.spec.nq), -1);
        for (size_t i = 0; i < rb->members.size(); ++i)
          for (Idx q : rb->members[i]) of[size_t(q)] = int64_t(i);
        ck.ints(m + "." + lbl + ".bin_of_query", stun::bin_of_query(to_engine_bins(*rb), c.spec.nq),
                of);
        ck.nums(m + "." + lbl + ".value_confidence",
                stun::value_confidence(to_engine_bins(*rb), c.u, c.queries),
                ref::value_conf(*rb, c.u, c.queries));
      }
      qInfo("%s M=%d zoom_k=%d left_out=%lld", c.spec.name.c_str(), M, rz.k,
            (long long)rz.left_out);
    }
    FINISH(ck);
  }

  void calibration_data() { add_case_rows(); }
  void calibration() {
    QFETCH(int, id);
    const CaseData& c = get_case(id);
    Checker ck(c.spec.name + "/calibration");
    const int64_t N = int64_t(c.queries.size());
    for (int M : {6, 11, 21}) {
      for (const ref::Bins& rb :
           {ref::zoomed(c.u, c.queries, M), ref::equal_mass(c.u, c.queries, M)}) {
        const std::string w =
            "M" + std::to_string(M) + (rb.kind == stun::BinningKind::Zoomed ? ".zoomed" : ".equal");
        const stun::Bins eb = to_engine_bins(rb);
        const std::vector<double> vt = ref::value_conf(rb, c.u, c.queries);
        for (const auto& m : ref::standard(c.spec.n_values)) {
          compare_cal(ck, w + ".rank." + spec_name(m), stun::calibrate(m, eb, c.R, c.pos, N),
                      ref::calibrate(m, rb, c.R, c.P, N, rb.conf));
          compare_cal(
              ck, w + ".value." + spec_name(m),
              stun::calibrate(m, eb, c.R, c.pos, N, stun::ConfidenceKind::Value, &c.u, &c.queries),
              ref::calibrate(m, rb, c.R, c.P, N, vt));
        }
      }
    }
    FINISH(ck);
  }

  void cleaning_data() { add_case_rows(); }
  void cleaning() {
    QFETCH(int, id);
    const CaseData& c = get_case(id);
    Checker ck(c.spec.name + "/cleaning");
    for (int steps : {10, 20, 7, 3})
      compare_clean(ck, "steps" + std::to_string(steps),
                    stun::query_cleaning(c.u, c.correct, c.queries, steps),
                    ref::cleaning(c.u, c.correct, c.queries, steps));
    compare_clean(ck, "default", stun::query_cleaning(c.u, c.correct, c.queries),
                  ref::cleaning(c.u, c.correct, c.queries, 10));
    FINISH(ck);
  }

  void evaluateMethod_data() { add_case_rows(); }
  void evaluateMethod() {
    QFETCH(int, id);
    const CaseData& c = get_case(id);
    Checker ck(c.spec.name + "/evaluate_method");
    stun::EvalOptions o;
    o.n_values = c.spec.n_values;
    o.num_edges = c.spec.num_edges;
    o.reduction = c.spec.reduction;
    o.binning = c.spec.binning;
    o.confidence = c.spec.confidence;
    o.cleaning_steps = c.spec.steps;
    const stun::MatrixF* sq = c.sq_q.cols > 0 ? &c.sq_q : nullptr;
    const stun::MethodEvaluation e = stun::evaluate_method(c.R, c.pos, sq, o);
    const ref::Eval r = ref::evaluate(c.R, c.P, sq, o);
    ck.eq("num_queries", e.num_queries, r.nq);
    ck.eq("num_evaluated", e.num_evaluated, r.n);
    ck.eq("num_culled", e.num_culled, r.culled);
    ck.ints("n_values", e.n_values, r.nv);
    for (int n : r.nv) {
      ck.truth("recall has n=" + std::to_string(n), e.recall.count(n) == 1);
      ck.truth("map has n=" + std::to_string(n), e.map.count(n) == 1);
      if (e.recall.count(n)) ck.num("recall@" + std::to_string(n), e.recall.at(n), r.recall.at(n));
      if (e.map.count(n)) ck.num("map@" + std::to_string(n), e.map.at(n), r.map.at(n));
    }
    compare_pr(ck, "pr", e.pr, r.pr);
    ck.num("ap_ranked", e.ap_ranked, r.ap_ranked);
    ck.ints("queries", e.queries, r.queries);
    ck.ints("correct", e.correct, r.correct);
    ck.truth("has_uncertainty differs", e.has_uncertainty == r.has_u);
    if (r.has_u) {
      ck.nums("u", e.u, r.u);
      compare_calset(ck, "calibration", e.calibration, r.calibration);
      compare_calset(ck, "equal_mass", e.equal_mass, r.equal_mass);
      compare_calset(ck, "value_conf", e.value_conf, r.value_conf);
      compare_clean(ck, "cleaning", e.cleaning, r.cleaning);
      qInfo(
          "%s: ref headline r@1=%.4f AP=%.4f ECE_r@1=%.4f zoom_k=%d left_out=%lld improvement=%.4f",
          c.spec.name.c_str(), r.recall.at(1), r.pr.ap, r.calibration.metrics[0].ece,
          r.calibration.bins.k, (long long)r.calibration.bins.left_out, r.cleaning.improvement);
    } else {
      ck.truth("Ds = 0 yet calibration metrics present", e.calibration.metrics.empty());
    }
    FINISH(ck);
  }

  // Binning, value confidence and cleaning on large synthetic u vectors, where
  // floor(0.001 N) is large enough for many zoom steps.
  void binningSynthetic_data() {
    QTest::addColumn<int>(
        "dist");  // 0 pareto0.8, 1 lognormal3, 2 grid, 3 uniform, 4 constant, 5 two values
    QTest::addColumn<int>("n");
    QTest::addColumn<int>("M");
    QTest::addColumn<int>("seed");
    QTest::newRow("pareto08_n20000_m11") << 0 << 20000 << 11 << 1;
    QTest::newRow("pareto08_n20000_m6") << 0 << 20000 << 6 << 2;
    QTest::newRow("pareto08_n20000_m21") << 0 << 20000 << 21 << 3;
    QTest::newRow("lognormal3_n20000_m11") << 1 << 20000 << 11 << 4;
    QTest::newRow("lognormal3_n5000_m21") << 1 << 5000 << 21 << 5;
    QTest::newRow("grid_n20000_m11") << 2 << 20000 << 11 << 6;
    QTest::newRow("grid_n20000_m21") << 2 << 20000 << 21 << 7;
    QTest::newRow("grid_n3000_m6") << 2 << 3000 << 6 << 8;
    QTest::newRow("uniform_n5000_m11") << 3 << 5000 << 11 << 9;
    QTest::newRow("constant_n3000_m11") << 4 << 3000 << 11 << 10;
    QTest::newRow("two_values_n2000_m11") << 5 << 2000 << 11 << 11;
    QTest::newRow("pareto08_n1_m11") << 0 << 1 << 11 << 12;
    QTest::newRow("pareto08_n3_m11") << 0 << 3 << 11 << 13;
    QTest::newRow("grid_n7_m11") << 2 << 7 << 11 << 14;
    QTest::newRow("uniform_n10_m11") << 3 << 10 << 11 << 15;
    QTest::newRow("uniform_n999_m2") << 3 << 999 << 2 << 16;
    QTest::newRow("pareto08_n1001_m3") << 0 << 1001 << 3 << 17;
  }
  void binningSynthetic() {
    QFETCH(int, dist);
    QFETCH(int, n);
    QFETCH(int, M);
    QFETCH(int, seed);
    Checker ck(std::string("binning_synthetic/") + QTest::currentDataTag());
    std::mt19937 g(static_cast<uint32_t>(seed));
    std::uniform_real_distribution<double> U(1e-9, 1.0);
    const int64_t total = int64_t(n) + int64_t(n) / 10 + 1;
    std::vector<double> u(static_cast<size_t>(total));
    for (auto& x : u) {
      switch (dist) {
        case 0:
          x = 0.01 * std::pow(U(g), -1.0 / 0.8);
          break;
        case 1:
          x = std::lognormal_distribution<double>(0.0, 3.0)(g);
          break;
        case 2:
          x = draw_var(VarDist::Grid, g);
          break;
        case 3:
          x = U(g);
          break;
        case 4:
          x = 0.375;
          break;
        case 5:
          x = U(g) < 0.97 ? 1.0 : 2.0;
          break;
      }
    }
    std::vector<Idx> all(static_cast<size_t>(total));
    std::iota(all.begin(), all.end(), 0);
    std::shuffle(all.begin(), all.end(), g);
    std::vector<Idx> qs(all.begin(), all.begin() + n);
    std::sort(qs.begin(), qs.end());
    if (dist == 2 && n >= 2) {
      u[size_t(qs.front())] = 0.5;
      u[size_t(qs.back())] = 10.5;
    }
    std::vector<char> correct(static_cast<size_t>(total));
    for (auto& x : correct) x = U(g) < 0.6 ? 1 : 0;

    const ref::Bins rz = ref::zoomed(u, qs, M);
    const ref::Bins re = ref::equal_mass(u, qs, M);
    compare_bins(ck, "zoomed", stun::zoomed_bins(u, qs, M), rz);
    compare_bins(ck, "equal_mass", stun::equal_mass_bins(u, qs, M), re);
    bool spread = false;
    for (Idx q : qs) spread = spread || u[size_t(q)] != u[size_t(qs[0])];
    for (const ref::Bins* rb : {&rz, &re}) {
      const std::string w = rb->kind == stun::BinningKind::Zoomed ? "zoomed" : "equal_mass";
      std::vector<int64_t> of(static_cast<size_t>(total), -1);
      for (size_t i = 0; i < rb->members.size(); ++i)
        for (Idx q : rb->members[i]) of[size_t(q)] = int64_t(i);
      ck.ints(w + ".bin_of_query", stun::bin_of_query(to_engine_bins(*rb), total), of);
      if (spread)
        ck.nums(w + ".value_confidence", stun::value_confidence(to_engine_bins(*rb), u, qs),
                ref::value_conf(*rb, u, qs));
    }
    for (int steps : {10, 20, 7})
      compare_clean(ck, "cleaning" + std::to_string(steps),
                    stun::query_cleaning(u, correct, qs, steps),
                    ref::cleaning(u, correct, qs, steps));
    qInfo("%s: zoom_k=%d left_out=%lld", QTest::currentDataTag(), rz.k, (long long)rz.left_out);
    FINISH(ck);
  }

  void histogramSpread_data() {
    QTest::addColumn<int>("kind");  // image recipe
    QTest::addColumn<int>("rows");
    QTest::addColumn<int>("cols");
    QTest::addColumn<int>("seed");
    QTest::newRow("colour_uniform_64x48") << 0 << 64 << 48 << 1;
    QTest::newRow("colour_low_contrast_31x37") << 1 << 31 << 37 << 2;
    QTest::newRow("colour_skewed_100x80") << 2 << 100 << 80 << 3;
    QTest::newRow("colour_greyish_20_30_32x32") << 3 << 32 << 32 << 4;
    QTest::newRow("colour_greyish_full_50x50") << 4 << 50 << 50 << 5;
    QTest::newRow("bgra_uniform_16x16") << 5 << 16 << 16 << 6;
    QTest::newRow("grey_uniform_32x32") << 6 << 32 << 32 << 7;
    QTest::newRow("grey_low_contrast_12x10") << 7 << 12 << 10 << 8;
    QTest::newRow("grey_constant_255_8x8") << 8 << 8 << 8 << 9;
    QTest::newRow("grey_two_values_40x10") << 9 << 40 << 10 << 10;
    QTest::newRow("grey_every_value_16x16") << 10 << 16 << 16 << 11;
    QTest::newRow("grey_1x1") << 6 << 1 << 1 << 12;
    QTest::newRow("colour_blocks_40x40") << 11 << 40 << 40 << 13;
    QTest::newRow("colour_uniform_200x150") << 0 << 200 << 150 << 14;
    // One pixel per bin, 40 (and 24) pixels: the cumulative reaches 0.25 / 0.75
    // exactly, where a floating-point running sum of count/total falls short.
    QTest::newRow("grey_quartile_tie_8x5") << 12 << 8 << 5 << 15;
    QTest::newRow("grey_quartile_tie_4x6") << 12 << 4 << 6 << 16;
  }
  void histogramSpread() {
    QFETCH(int, kind);
    QFETCH(int, rows);
    QFETCH(int, cols);
    QFETCH(int, seed);
    Checker ck(std::string("histogram_spread/") + QTest::currentDataTag());
    std::mt19937 g(static_cast<uint32_t>(seed));
    auto ui = [&](int lo, int hi) { return uint8_t(lo + int(g() % uint32_t(hi - lo + 1))); };
    cv::Mat img;
    const bool colour = kind <= 5 || kind == 11;
    img.create(rows, cols, kind == 5 ? CV_8UC4 : colour ? CV_8UC3 : CV_8UC1);
    for (int y = 0; y < rows; ++y)
      for (int x = 0; x < cols; ++x) {
        uint8_t* p = img.ptr<uint8_t>(y) + size_t(x) * size_t(img.channels());
        switch (kind) {
          case 0:
          case 5:
            for (int ch = 0; ch < img.channels(); ++ch) p[ch] = ui(0, 255);
            break;
          case 1:
            for (int ch = 0; ch < 3; ++ch) p[ch] = ui(90, 150);
            break;
          case 2:
            for (int ch = 0; ch < 3; ++ch)
              p[ch] = uint8_t(255.0 * std::pow(double(ui(0, 255)) / 255.0, 3.0));
            break;
          case 3: {
            const uint8_t v = ui(20, 30);
            p[0] = p[1] = p[2] = v;
            break;
          }
          case 4: {
            const uint8_t v = ui(0, 255);
            p[0] = p[1] = p[2] = v;
            break;
          }
          case 6:
            p[0] = ui(0, 255);
            break;
          case 7:
            p[0] = ui(100, 110);
            break;
          case 8:
            p[0] = 255;
            break;
          case 9:
            p[0] = (x + y) % 2 ? 30 : 200;
            break;
          case 10:
            p[0] = uint8_t(y * 16 + x);
            break;
          case 12:
            p[0] = uint8_t(6 * (y * cols + x));
            break;
          case 11: {
            const int b = ((x / 10) + (y / 10)) % 4;
            p[0] = uint8_t(40 * b);
            p[1] = uint8_t(60 * b);
            p[2] = uint8_t(50 + 20 * b);
            break;
          }
        }
      }
    const std::array<double, 255> rh = ref::grey_hist(img);
    const std::array<double, 255> eh = stun::grey_histogram(img);
    ck.nums("grey_histogram", eh, rh, 0.0);
    ck.num("histogram_spread(ref hist)", stun::histogram_spread(rh), ref::hs(rh));
    ck.num("histogram_spread(image)", stun::histogram_spread(img), ref::hs(rh));
    qInfo("%s: ref HS=%.6f", QTest::currentDataTag(), ref::hs(rh));
    FINISH(ck);
  }
};

QTEST_APPLESS_MAIN(ReferenceParityTest)
#include "reference_parity_test.moc"
