#pragma once
// One split of a place-recognition dataset: image names and UTM positions of
// database and queries, plus the thresholds of the NetVLAD structure files.

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "core/util/matrix.h"

namespace stun {

// A per-image attribute: MSLS's night and view_direction, the synthetic
// city's nuisance ground truth, the city of a pooled MSLS run. Numbers (NaN
// where unknown) or text labels, one per image.
struct Attribute {
  enum class Kind { Number, Text };
  std::string name;
  Kind kind = Kind::Number;
  std::vector<double> numbers;      // Kind::Number
  std::vector<std::string> labels;  // Kind::Text

  size_t size() const { return kind == Kind::Number ? numbers.size() : labels.size(); }
  bool is_text() const { return kind == Kind::Text; }
  // The value of image i as text (numbers in shortest form, "" for NaN).
  std::string text(size_t i) const;
  // The distinct labels in order of first appearance (Kind::Text).
  std::vector<std::string> levels() const;
};

// The attribute named `name` of `attributes`, or null.
const Attribute* find_attribute(const std::vector<Attribute>& attributes, const std::string& name);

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
  // Per-image attributes, each with one value per query (per database image).
  std::vector<Attribute> q_attributes, db_attributes;

  int64_t num_db() const { return utm_db.rows; }
  int64_t num_queries() const { return utm_q.rows; }
  // The STUN protocol's evaluation radius: sqrt(nonTrivPosDistSqThr).
  double stun_radius() const { return std::sqrt(non_triv_pos_dist_sq_thr); }
};

// Image names are relative paths inside their root folder. The problem with
// `name` ("is empty", "is an absolute path", "leaves its root with '..'", "holds a NUL
// byte"), or "" when it is fine. Judged on the normalised name alone, so
// nothing is opened to decide.
std::string image_name_problem(const std::string& name);

// Whether names outside their roots are allowed: stun --allow-outside-root,
// the explicit escape for a user whose names are absolute paths on purpose.
// Process-wide; off by default.
void set_allow_outside_root(bool allow);
bool allow_outside_root();

// Throws StunError(what + ...) naming the first database or query image
// whose name leaves its root (unless allow_outside_root()). Empty names are
// refused too unless `allow_empty` (a run file evaluated from descriptors
// alone has no image names).
void check_image_names(const PlaceDataset& d, const std::string& what, bool allow_empty = false);

// `root`/`name`, the one way every reader finds a dataset image. An empty
// path when the name leaves its root and that is not allowed: nothing
// outside the dataset is ever opened.
std::filesystem::path dataset_image_path(const std::string& root, const std::string& name);

// Metres between query q and database image db (UTM easting and northing).
double metres_between(const PlaceDataset& d, int64_t q, int64_t db);

// The corners of every database and query position; empty when there are none.
struct UtmBounds {
  double min_east = 0, min_north = 0, max_east = 0, max_north = 0;
  bool empty = true;
};
UtmBounds utm_bounds(const PlaceDataset& d);

// Throws StunError naming `what` when names and positions disagree in count,
// positions are not N x 2, or hold NaN; or an attribute has no name, a name
// used twice, or not one value per image.
void validate_dataset(const PlaceDataset& d, const std::string& what);

// Removes the database images with drop_db[i] and the queries with
// drop_q[i] (shorter vectors keep the rest): names, positions and attribute
// values together.
void drop_images(PlaceDataset& d, const std::vector<bool>& drop_db,
                 const std::vector<bool>& drop_q);

// The attribute part of validate_dataset (the run file's checks call it).
void validate_attributes(const PlaceDataset& d, const std::string& what);

}  // namespace stun
