#include "core/eval/positives.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nanoflann.hpp>

#include "core/util/eigen.h"
#include "core/util/error.h"

namespace stun {
namespace {

// An N x 2 UTM matrix (easting, northing) as Eigen sees it: two columns known
// at compile time, so the tree's distance loop is unrolled.
using UtmPoints = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>>;

UtmPoints utm_points(const MatrixD& utm) { return {utm.data.data(), Eigen::Index(utm.rows), 2}; }

// nanoflann's k-d tree over the rows of a UtmPoints, squared Euclidean metric.
using UtmTree = nanoflann::KDTreeEigenMatrixAdaptor<UtmPoints, 2, nanoflann::metric_L2_Simple>;
constexpr int kLeafSize = 16;

// Collects candidates within a slightly enlarged squared radius; the exact
// `<= r` test is applied afterwards on the original coordinates.
struct CandidateSet {
  double radius_sq;
  std::vector<Eigen::Index>& out;
  void init() { out.clear(); }
  size_t size() const { return out.size(); }
  bool full() const { return true; }
  double worstDist() const { return radius_sq; }
  bool addPoint(double dist, Eigen::Index index) {
    if (dist <= radius_sq) out.push_back(index);
    return true;
  }
};

}  // namespace

bool Positives::contains(int64_t q, int64_t db) const {
  return std::binary_search(begin(q), end(q), db);
}

Positives positives_within_radius(const MatrixD& utm_db, const MatrixD& utm_q, double radius_m,
                                  const JobContext& ctx) {
  if (utm_db.cols != 2 || utm_q.cols != 2) {
    throw StunError("UTM positions must be N x 2 (easting, northing); got database " +
                    utm_db.shape() + " and queries " + utm_q.shape());
  }
  if (!(radius_m >= 0.0) || !std::isfinite(radius_m)) {
    throw StunError("evaluation radius must be a finite number >= 0, got " +
                    std::to_string(radius_m));
  }

  Positives p;
  p.offsets.assign(size_t(utm_q.rows + 1), 0);
  if (utm_db.rows == 0) return p;

  const UtmPoints db = utm_points(utm_db);
  const UtmTree tree(2, std::cref(db), kLeafSize);
  const double r2 = radius_m * radius_m;
  // Enlarged so floating-point differences in the tree's distance never drop
  // a point that passes the exact test below.
  const double search_r2 = r2 * (1.0 + 1e-9) + 1e-9;

  std::vector<Eigen::Index> candidates;
  std::vector<int64_t> row;
  nanoflann::SearchParams params(32, 0.0f, false);
  for (int64_t q = 0; q < utm_q.rows; ++q) {
    if ((q & 1023) == 0) {
      ctx.check_stop();
      ctx.report("positives", double(q), double(utm_q.rows));
    }
    const double pt[2] = {utm_q(q, 0), utm_q(q, 1)};
    CandidateSet set{search_r2, candidates};
    set.init();
    tree.index->findNeighbors(set, pt, params);
    row.clear();
    for (Eigen::Index i : candidates) {
      const double dx = db(i, 0) - pt[0];
      const double dy = db(i, 1) - pt[1];
      if (dx * dx + dy * dy <= r2) row.push_back(int64_t(i));
    }
    std::sort(row.begin(), row.end());
    p.indices.insert(p.indices.end(), row.begin(), row.end());
    p.offsets[size_t(q + 1)] = int64_t(p.indices.size());
  }
  ctx.report("positives", double(utm_q.rows), double(utm_q.rows));
  return p;
}

std::vector<double> nearest_metres(const MatrixD& from, const MatrixD& to) {
  if (from.cols != 2 || to.cols != 2) {
    throw StunError("UTM positions must be N x 2 (easting, northing); got " + from.shape() +
                    " and " + to.shape());
  }
  std::vector<double> out(size_t(from.rows), std::numeric_limits<double>::infinity());
  if (to.rows == 0) return out;
  const UtmPoints points = utm_points(to);
  const UtmTree tree(2, std::cref(points), kLeafSize);
  // The built tree is only read: every thread searches it.
#pragma omp parallel for schedule(static)
  for (int64_t i = 0; i < from.rows; ++i) {
    const double pt[2] = {from(i, 0), from(i, 1)};
    Eigen::Index index = 0;
    double d2 = 0;
    tree.index->knnSearch(pt, 1, &index, &d2);
    const double dx = points(index, 0) - pt[0], dy = points(index, 1) - pt[1];
    out[size_t(i)] = std::sqrt(dx * dx + dy * dy);
  }
  return out;
}

void validate_positives(const Positives& p, int64_t num_queries, int64_t num_db,
                        const std::string& what) {
  if (p.num_queries() != num_queries) {
    throw StunError(what + ": positives have " + std::to_string(p.num_queries()) +
                    " rows, expected " + std::to_string(num_queries) + " (one per query)");
  }
  if (p.offsets.empty() || p.offsets.front() != 0 ||
      p.offsets.back() != int64_t(p.indices.size())) {
    throw StunError(what + ": positives offsets do not span the index list");
  }
  for (int64_t q = 0; q < num_queries; ++q) {
    if (p.offsets[size_t(q + 1)] < p.offsets[size_t(q)]) {
      throw StunError(what + ": positives offsets decrease at query " + std::to_string(q));
    }
  }
  for (int64_t q = 0; q < num_queries; ++q) {
    for (const int64_t* it = p.begin(q); it != p.end(q); ++it) {
      if (*it < 0 || *it >= num_db) {
        throw StunError(what + ": positive index " + std::to_string(*it) + " of query " +
                        std::to_string(q) + " is outside the database (0.." +
                        std::to_string(num_db - 1) + ")");
      }
      if (it != p.begin(q) && *it <= *(it - 1)) {
        throw StunError(what + ": positives of query " + std::to_string(q) +
                        " are not strictly ascending");
      }
    }
  }
}

std::vector<int64_t> evaluated_queries(const Positives& p) {
  std::vector<int64_t> out;
  for (int64_t q = 0; q < p.num_queries(); ++q) {
    if (p.count(q) > 0) out.push_back(q);
  }
  return out;
}

}  // namespace stun
