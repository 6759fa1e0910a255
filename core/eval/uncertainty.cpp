#include "core/eval/uncertainty.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/util/eigen.h"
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
  // Per-row reductions over the variances, in double.
  const RowMajorMatrix<double> v = eigen_map(sigma_sq).cast<double>();
  Eigen::VectorXd u;
  switch (red) {
    case Reduction::MeanSigmaSq:
      u = v.rowwise().mean();
      break;
    case Reduction::MeanSigma:
      u = v.array().sqrt().matrix().rowwise().mean();
      break;
    case Reduction::MeanLogSigmaSq:
      u = v.array().log().matrix().rowwise().mean();
      break;
    case Reduction::HarmonicMean:
      u = v.array().inverse().matrix().rowwise().mean().cwiseInverse();
      break;
  }
  return std::vector<double>(u.data(), u.data() + u.size());
}

double pair_uncertainty(const MatrixF& q_sigma_sq, const MatrixF& db_sigma_sq, const Retrieval& r,
                        int64_t q, int64_t rank) {
  STUN_CHECK_EQ(q_sigma_sq.cols, db_sigma_sq.cols, "variance widths differ");
  STUN_CHECK_GT(q_sigma_sq.cols, 0, "no variance");
  return (eigen_row(q_sigma_sq, q).cast<double>() +
          eigen_row(db_sigma_sq, r.preds(q, rank)).cast<double>())
      .mean();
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
