#include "core/eval/rank_correlation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

#include "core/util/eigen.h"
#include "core/util/error.h"

namespace stun {

std::vector<double> average_ranks(const std::vector<double>& x) {
  const size_t n = x.size();
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), size_t(0));
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return x[a] < x[b]; });
  std::vector<double> ranks(n);
  for (size_t i = 0; i < n;) {
    size_t j = i;
    while (j + 1 < n && x[order[j + 1]] == x[order[i]]) ++j;
    const double r = 0.5 * double(i + j) + 1.0;
    for (size_t t = i; t <= j; ++t) ranks[order[t]] = r;
    i = j + 1;
  }
  return ranks;
}

double spearman(const std::vector<double>& x, const std::vector<double>& y) {
  if (x.size() != y.size()) {
    throw StunError("rank correlation of series of different lengths (" + std::to_string(x.size()) +
                    " and " + std::to_string(y.size()) + ")");
  }
  const size_t n = x.size();
  if (n < 2) return std::numeric_limits<double>::quiet_NaN();
  const std::vector<double> rx = average_ranks(x), ry = average_ranks(y);
  // Pearson's correlation of the ranks, centred on their common mean.
  const Eigen::ArrayXd cx = eigen_vector(rx.data(), int64_t(n)).array() - 0.5 * double(n + 1);
  const Eigen::ArrayXd cy = eigen_vector(ry.data(), int64_t(n)).array() - 0.5 * double(n + 1);
  const double sxy = (cx * cy).sum(), sxx = cx.square().sum(), syy = cy.square().sum();
  if (sxx <= 0 || syy <= 0) return std::numeric_limits<double>::quiet_NaN();
  return sxy / std::sqrt(sxx * syy);
}

}  // namespace stun
