#include "core/eval/binning.h"

#include <algorithm>
#include <cmath>

#include "core/util/error.h"

namespace stun {

std::string to_string(BinningKind k) { return k == BinningKind::Zoomed ? "zoomed" : "equal-mass"; }

BinningKind parse_binning(const std::string& text) {
  if (text == "zoomed") return BinningKind::Zoomed;
  if (text == "equal-mass" || text == "equal_mass" || text == "quantile") {
    return BinningKind::EqualMass;
  }
  throw StunError("unknown binning '" + text + "' (use zoomed or equal-mass)");
}

std::vector<int64_t> Bins::counts() const {
  std::vector<int64_t> c;
  for (const auto& m : members) c.push_back(int64_t(m.size()));
  return c;
}

namespace {

// numpy.linspace(lo, hi, n): lo + i * (hi - lo) / (n - 1), the last exactly hi.
std::vector<double> linspace(double lo, double hi, int n) {
  std::vector<double> e(static_cast<size_t>(n));
  const double step = (hi - lo) / double(n - 1);
  for (int i = 0; i < n; ++i) e[size_t(i)] = lo + double(i) * step;
  e[size_t(n - 1)] = hi;
  return e;
}

std::vector<double> rank_confidence(int num_edges) {
  std::vector<double> c;
  c.reserve(size_t(std::max(0, num_edges - 1)));
  for (int i = 0; i < num_edges - 1; ++i)
    c.push_back(double(num_edges - 1 - i) / double(num_edges - 1));
  return c;
}

void check_args(const std::vector<double>& u, const std::vector<int64_t>& queries, int num_edges) {
  if (num_edges < 2) {
    throw StunError("binning needs at least 2 edges (1 bin), got " + std::to_string(num_edges));
  }
  if (queries.empty()) throw StunError("binning: no queries to bin");
  for (int64_t q : queries) {
    STUN_CHECK_GE(q, 0, "query index outside the uncertainty vector");
    STUN_CHECK_LT(size_t(q), u.size(), "query index outside the uncertainty vector");
    if (!std::isfinite(u[size_t(q)])) {
      throw StunError("uncertainty of query " + std::to_string(q) + " is not finite");
    }
  }
}

// Assigns queries to bins over `edges`: [e_i, e_{i+1}) and the last closed.
std::vector<std::vector<int64_t>> assign(const std::vector<double>& edges,
                                         const std::vector<double>& u,
                                         const std::vector<int64_t>& queries) {
  const size_t nb = edges.size() - 1;
  std::vector<std::vector<int64_t>> members(nb);
  for (int64_t q : queries) {
    const double v = u[size_t(q)];
    if (v < edges.front() || v > edges.back()) continue;
    // First edge greater than v, minus one, is the bin; v == last edge -> last bin.
    size_t i = size_t(std::upper_bound(edges.begin(), edges.end(), v) - edges.begin());
    i = (i == 0) ? 0 : i - 1;
    if (i >= nb) i = nb - 1;
    members[i].push_back(q);
  }
  return members;
}

}  // namespace

Bins zoomed_bins(const std::vector<double>& u, const std::vector<int64_t>& queries, int num_edges) {
  check_args(u, queries, num_edges);
  double lo = u[size_t(queries.front())], hi = lo;
  for (int64_t q : queries) {
    lo = std::min(lo, u[size_t(q)]);
    hi = std::max(hi, u[size_t(q)]);
  }
  const std::vector<double> parent = linspace(lo, hi, num_edges);
  const int64_t threshold = int64_t(std::floor(0.001 * double(queries.size())));
  Bins b;
  b.kind = BinningKind::Zoomed;
  b.confidence = rank_confidence(num_edges);
  for (int k = 0;; ++k) {
    b.edges = linspace(parent[0], parent[size_t(num_edges - 1 - k)], num_edges);
    b.members = assign(b.edges, u, queries);
    b.zoom_k = k;
    if (int64_t(b.members.back().size()) > threshold || k >= num_edges - 2) break;
  }
  int64_t binned = 0;
  for (const auto& m : b.members) binned += int64_t(m.size());
  b.left_out = int64_t(queries.size()) - binned;
  return b;
}

Bins equal_mass_bins(const std::vector<double>& u, const std::vector<int64_t>& queries,
                     int num_edges) {
  check_args(u, queries, num_edges);
  std::vector<int64_t> order(queries);
  std::sort(order.begin(), order.end(), [&](int64_t a, int64_t b) {
    return u[size_t(a)] < u[size_t(b)] || (u[size_t(a)] == u[size_t(b)] && a < b);
  });
  const int64_t n = int64_t(order.size()), nb = num_edges - 1;
  Bins b;
  b.kind = BinningKind::EqualMass;
  b.confidence = rank_confidence(num_edges);
  b.members.resize(size_t(nb));
  b.edges.resize(size_t(num_edges));
  for (int64_t i = 0; i < nb; ++i) {
    const int64_t s = i * n / nb, e = (i + 1) * n / nb;
    b.members[size_t(i)].assign(order.begin() + s, order.begin() + e);
    std::sort(b.members[size_t(i)].begin(), b.members[size_t(i)].end());
    b.edges[size_t(i)] = u[size_t(order[size_t(std::min(s, n - 1))])];
  }
  b.edges[size_t(nb)] = u[size_t(order.back())];
  return b;
}

Bins make_bins(BinningKind kind, const std::vector<double>& u, const std::vector<int64_t>& queries,
               int num_edges) {
  return kind == BinningKind::Zoomed ? zoomed_bins(u, queries, num_edges)
                                     : equal_mass_bins(u, queries, num_edges);
}

std::vector<int64_t> bin_of_query(const Bins& b, int64_t num_queries) {
  std::vector<int64_t> out(size_t(num_queries), -1);
  for (size_t i = 0; i < b.members.size(); ++i) {
    for (int64_t q : b.members[i]) out[size_t(q)] = int64_t(i);
  }
  return out;
}

}  // namespace stun
