#include "core/io/place_dataset.h"

#include <algorithm>
#include <sstream>

#include "core/util/eigen.h"
#include "core/util/error.h"

namespace stun {

double metres_between(const PlaceDataset& d, int64_t q, int64_t db) {
  return (eigen_row(d.utm_q, q) - eigen_row(d.utm_db, db)).norm();
}

UtmBounds utm_bounds(const PlaceDataset& d) {
  UtmBounds b;
  for (const MatrixD* m : {&d.utm_db, &d.utm_q}) {
    if (m->rows == 0 || m->cols != 2) continue;
    const auto p = eigen_map(*m);
    const Eigen::RowVector2d lo = p.colwise().minCoeff(), hi = p.colwise().maxCoeff();
    if (b.empty) {
      b = {lo(0), lo(1), hi(0), hi(1), false};
    } else {
      b.min_east = std::min(b.min_east, lo(0));
      b.min_north = std::min(b.min_north, lo(1));
      b.max_east = std::max(b.max_east, hi(0));
      b.max_north = std::max(b.max_north, hi(1));
    }
  }
  return b;
}

namespace {

std::string format_point(const MatrixD& utm, int64_t row) {
  std::ostringstream out;
  out << "(" << utm(row, 0) << ", " << utm(row, 1) << ")";
  return out.str();
}

// `kind` is "database" or "query", `matrix` the member's name for messages.
void check_positions(const MatrixD& utm, const std::vector<std::string>& names,
                     const std::string& kind, const std::string& matrix, const std::string& what) {
  const int64_t count = static_cast<int64_t>(names.size());
  const bool empty_and_unshaped = utm.rows == 0 && utm.cols == 0;
  if (utm.cols != 2 && !(empty_and_unshaped && count == 0)) {
    throw StunError(what + ": " + matrix + " has shape " + utm.shape() + ", expected Nx2");
  }
  if (utm.data.size() != static_cast<size_t>(utm.rows * utm.cols)) {
    throw StunError(what + ": " + matrix + " holds " + std::to_string(utm.data.size()) +
                    " values but has shape " + utm.shape());
  }
  if (utm.rows != count) {
    throw StunError(what + ": " + std::to_string(count) + " " + kind + " image names but " +
                    std::to_string(utm.rows) + " " + kind + " positions");
  }
  for (int64_t i = 0; i < utm.rows; ++i) {
    if (!std::isfinite(utm(i, 0)) || !std::isfinite(utm(i, 1))) {
      throw StunError(what + ": " + kind + " position " + std::to_string(i) + " ('" +
                      names[size_t(i)] + "') is not finite: " + format_point(utm, i));
    }
  }
}

void check_threshold(double value, const std::string& field, const std::string& what) {
  if (!std::isfinite(value) || value < 0) {
    throw StunError(what + ": " + field + " is " + std::to_string(value) +
                    ", expected a finite value >= 0");
  }
}

}  // namespace

void validate_dataset(const PlaceDataset& d, const std::string& what) {
  check_positions(d.utm_db, d.db_images, "database", "utm_db", what);
  check_positions(d.utm_q, d.q_images, "query", "utm_q", what);
  check_threshold(d.pos_dist_thr, "posDistThr", what);
  check_threshold(d.pos_dist_sq_thr, "posDistSqThr", what);
  check_threshold(d.non_triv_pos_dist_sq_thr, "nonTrivPosDistSqThr", what);
}

}  // namespace stun
