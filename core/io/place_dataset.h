#pragma once
// One split of a place-recognition dataset: image names and UTM positions of
// database and queries, plus the thresholds of the NetVLAD structure files.

#include <cmath>
#include <string>
#include <vector>

#include "core/util/matrix.h"

namespace stun {

struct PlaceDataset {
  std::string name;     // e.g. "pitts30k"
  std::string split;    // dbStruct.whichSet: "train", "val" or "test"
  std::string db_root;  // folder the db image names are relative to (may be empty)
  std::string q_root;   // folder the query image names are relative to
  std::vector<std::string> db_images;
  std::vector<std::string> q_images;
  MatrixD utm_db;  // Ndb x 2: easting, northing (metres)
  MatrixD utm_q;   // Nq x 2
  double pos_dist_thr = 25.0;
  double pos_dist_sq_thr = 625.0;
  double non_triv_pos_dist_sq_thr = 100.0;

  int64_t num_db() const { return utm_db.rows; }
  int64_t num_queries() const { return utm_q.rows; }
  // The STUN protocol's evaluation radius: sqrt(nonTrivPosDistSqThr).
  double stun_radius() const { return std::sqrt(non_triv_pos_dist_sq_thr); }
};

// Metres between query q and database image db (UTM easting and northing).
double metres_between(const PlaceDataset& d, int64_t q, int64_t db);

// The corners of every database and query position; empty when there are none.
struct UtmBounds {
  double min_east = 0, min_north = 0, max_east = 0, max_north = 0;
  bool empty = true;
};
UtmBounds utm_bounds(const PlaceDataset& d);

// Throws StunError naming `what` when names and positions disagree in count,
// positions are not N x 2, or hold NaN.
void validate_dataset(const PlaceDataset& d, const std::string& what);

}  // namespace stun
