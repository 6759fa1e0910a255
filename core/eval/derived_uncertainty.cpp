#include "core/eval/derived_uncertainty.h"

#include <algorithm>
#include <cmath>

#include "core/util/error.h"

namespace stun {

std::string to_string(DerivedKind k) {
  switch (k) {
    case DerivedKind::L2:
      return "l2";
    case DerivedKind::PA:
      return "pa";
    case DerivedKind::SUE:
      return "sue";
  }
  return "?";
}

std::vector<DerivedKind> parse_derived_kinds(const std::string& text) {
  if (text == "none" || text.empty()) return {};
  if (text == "all") return {DerivedKind::L2, DerivedKind::PA, DerivedKind::SUE};
  std::vector<DerivedKind> out;
  size_t start = 0;
  while (start <= text.size()) {
    const size_t comma = text.find(',', start);
    const std::string item =
        text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    DerivedKind k;
    if (item == "l2")
      k = DerivedKind::L2;
    else if (item == "pa")
      k = DerivedKind::PA;
    else if (item == "sue")
      k = DerivedKind::SUE;
    else
      throw StunError("unknown derived uncertainty '" + item +
                      "' (expected a list of l2, pa, sue; or all, none)");
    if (std::find(out.begin(), out.end(), k) == out.end()) out.push_back(k);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

int64_t derived_min_k(DerivedKind k) { return k == DerivedKind::PA ? 2 : 1; }

namespace {

void require_k(const Retrieval& r, int64_t need, const std::string& what) {
  if (r.k() < need) {
    throw StunError(what + " needs the " + std::to_string(need) +
                    " nearest database images per query, but the retrieval stores K = " +
                    std::to_string(r.k()));
  }
}

double squared(float d) { return std::max(0.0, double(d)); }
double distance(float d) { return std::sqrt(squared(d)); }

}  // namespace

std::vector<double> l2_uncertainty(const Retrieval& r) {
  require_k(r, 1, "the L2 uncertainty");
  std::vector<double> u(size_t(r.num_queries()));
  for (int64_t q = 0; q < r.num_queries(); ++q) u[size_t(q)] = distance(r.dists(q, 0));
  return u;
}

std::vector<double> pa_uncertainty(const Retrieval& r) {
  require_k(r, 2, "the PA uncertainty (d1/d2)");
  std::vector<double> u(size_t(r.num_queries()));
  for (int64_t q = 0; q < r.num_queries(); ++q) {
    const double d1 = distance(r.dists(q, 0)), d2 = distance(r.dists(q, 1));
    // Sorted ascending, so d2 = 0 implies d1 = 0: two exact duplicates.
    u[size_t(q)] = d2 > 0.0 ? std::min(1.0, d1 / d2) : 1.0;
  }
  return u;
}

std::vector<double> sue_uncertainty(const Retrieval& r, const MatrixD& utm_db,
                                    const SueOptions& opt) {
  if (opt.k < 1) throw StunError("SUE needs k >= 1 neighbours, got " + std::to_string(opt.k));
  if (!(opt.slope >= 0.0) || !std::isfinite(opt.slope))
    throw StunError("SUE's slope must be a finite number >= 0");
  require_k(r, 1, "SUE");
  if (utm_db.cols != 2) throw StunError("SUE needs database positions (N x 2)");
  const bool cap = opt.cap_m > 0.0;
  const size_t k = size_t(std::min(opt.k, r.k()));
  auto d = [&](int64_t q, size_t i) {
    return opt.squared ? squared(r.dists(q, int64_t(i))) : distance(r.dists(q, int64_t(i)));
  };
  std::vector<double> u(size_t(r.num_queries())), w(k);
  for (int64_t q = 0; q < r.num_queries(); ++q) {
    const double d0 = d(q, 0);
    double sum = 0.0;
    for (size_t i = 0; i < k; ++i) {
      w[i] = std::exp(-opt.slope * (d(q, i) - d0));
      sum += w[i];
    }
    double me = 0.0, mn = 0.0;
    for (size_t i = 0; i < k; ++i) {
      const int64_t j = r.preds(q, int64_t(i));
      if (j < 0 || j >= utm_db.rows)
        throw StunError("SUE: database index " + std::to_string(j) + " has no position");
      w[i] /= sum;
      me += w[i] * utm_db(j, 0);
      mn += w[i] * utm_db(j, 1);
    }
    double ve = 0.0, vn = 0.0;
    for (size_t i = 0; i < k; ++i) {
      const int64_t j = r.preds(q, int64_t(i));
      double oe = utm_db(j, 0) - me, on = utm_db(j, 1) - mn;
      if (cap) {
        oe = std::min(opt.cap_m, oe);
        on = std::min(opt.cap_m, on);
      }
      ve += w[i] * oe * oe;
      vn += w[i] * on * on;
    }
    u[size_t(q)] = 0.5 * (ve + vn);
  }
  return u;
}

std::vector<double> derived_uncertainty(DerivedKind kind, const Retrieval& r, const MatrixD& utm_db,
                                        const SueOptions& opt) {
  switch (kind) {
    case DerivedKind::L2:
      return l2_uncertainty(r);
    case DerivedKind::PA:
      return pa_uncertainty(r);
    case DerivedKind::SUE:
      return sue_uncertainty(r, utm_db, opt);
  }
  return {};
}

}  // namespace stun
