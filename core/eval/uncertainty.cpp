#include "core/eval/uncertainty.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/util/error.h"

namespace stun {

std::string to_string(Reduction r) {
  switch (r) {
    case Reduction::MeanSigmaSq:
      return "mean-sigma-sq";
    case Reduction::MeanSigma:
      return "mean-sigma";
    case Reduction::MeanLogSigmaSq:
      return "mean-log-sigma-sq";
    case Reduction::HarmonicMean:
      return "harmonic-mean";
  }
  return "?";
}

Reduction parse_reduction(const std::string& text) {
  for (Reduction r : {Reduction::MeanSigmaSq, Reduction::MeanSigma, Reduction::MeanLogSigmaSq,
                      Reduction::HarmonicMean}) {
    if (text == to_string(r)) return r;
  }
  throw StunError("unknown uncertainty reduction '" + text +
                  "' (use mean-sigma-sq, mean-sigma, mean-log-sigma-sq or harmonic-mean)");
}

std::vector<double> scalar_uncertainty(const MatrixF& sigma_sq, Reduction red) {
  if (sigma_sq.cols < 1) throw StunError("uncertainty needs at least one variance per query");
  std::vector<double> u(static_cast<size_t>(sigma_sq.rows));
  const double ds = double(sigma_sq.cols);
  for (int64_t q = 0; q < sigma_sq.rows; ++q) {
    const float* row = sigma_sq.row(q);
    double s = 0.0;
    for (int64_t d = 0; d < sigma_sq.cols; ++d) {
      const double v = row[d];
      switch (red) {
        case Reduction::MeanSigmaSq:
          s += v;
          break;
        case Reduction::MeanSigma:
          s += std::sqrt(v);
          break;
        case Reduction::MeanLogSigmaSq:
          s += std::log(v);
          break;
        case Reduction::HarmonicMean:
          s += 1.0 / v;
          break;
      }
    }
    u[size_t(q)] = (red == Reduction::HarmonicMean) ? ds / s : s / ds;
  }
  return u;
}

double pair_uncertainty(const MatrixF& q_sigma_sq, const MatrixF& db_sigma_sq, const Retrieval& r,
                        int64_t q, int64_t rank) {
  STUN_CHECK(q_sigma_sq.cols == db_sigma_sq.cols && q_sigma_sq.cols > 0, "variance widths differ");
  const float* a = q_sigma_sq.row(q);
  const float* b = db_sigma_sq.row(r.preds(q, rank));
  double s = 0.0;
  for (int64_t d = 0; d < q_sigma_sq.cols; ++d) s += double(a[d]) + double(b[d]);
  return s / double(q_sigma_sq.cols);
}

double uncertainty_spread(std::vector<double> u) {
  if (u.size() < 2) return 0.0;
  std::sort(u.begin(), u.end());
  // Nearest rank: the smallest value with at least p of the set at or below it.
  auto rank = [&](double p) {
    const size_t k = size_t(std::ceil(p * double(u.size())));
    return u[std::min(u.size() - 1, k == 0 ? 0 : k - 1)];
  };
  const double lo = rank(0.1), hi = rank(0.9);
  if (!(hi > 0)) return 0.0;
  if (!(lo > 0)) return std::numeric_limits<double>::infinity();
  return std::log(hi / lo);
}

}  // namespace stun
