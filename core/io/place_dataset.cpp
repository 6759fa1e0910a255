#include "core/io/place_dataset.h"

#include <atomic>

#include <algorithm>
#include <cstdio>
#include <set>
#include <sstream>

#include "core/util/eigen.h"
#include "core/util/error.h"

namespace stun {

std::string Attribute::text(size_t i) const {
  if (kind == Kind::Text) return labels.at(i);
  const double v = numbers.at(i);
  if (!std::isfinite(v)) return "";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}

std::vector<std::string> Attribute::levels() const {
  std::vector<std::string> out;
  std::set<std::string> seen;
  for (const auto& l : labels)
    if (seen.insert(l).second) out.push_back(l);
  return out;
}

const Attribute* find_attribute(const std::vector<Attribute>& attributes, const std::string& name) {
  for (const auto& a : attributes)
    if (a.name == name) return &a;
  return nullptr;
}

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

void check_attributes(const std::vector<Attribute>& attributes, size_t count,
                      const std::string& kind, const std::string& what) {
  std::set<std::string> names;
  for (const auto& a : attributes) {
    if (a.name.empty()) throw StunError(what + ": a " + kind + " attribute has no name");
    if (!names.insert(a.name).second) {
      throw StunError(what + ": two " + kind + " attributes are named '" + a.name + "'");
    }
    const size_t other = a.kind == Attribute::Kind::Number ? a.labels.size() : a.numbers.size();
    if (a.size() != count || other != 0) {
      throw StunError(what + ": " + kind + " attribute '" + a.name + "' has " +
                      std::to_string(a.size()) + " values for " + std::to_string(count) + " " +
                      kind + " images");
    }
  }
}

}  // namespace

namespace {

std::atomic<bool> g_allow_outside_root{false};

}  // namespace

std::string image_name_problem(const std::string& name) {
  if (name.empty()) return "is empty";
  if (name.find('\0') != std::string::npos) return "holds a NUL byte";
  const std::filesystem::path p(name);
  if (p.is_absolute() || name.front() == '/') return "is an absolute path";
  const std::filesystem::path n = p.lexically_normal();
  if (!n.empty() && *n.begin() == "..") return "leaves its root with '..'";
  return "";
}

namespace {

// Whether an image_name_problem() is a name leaving its root (which
// --allow-outside-root permits), not a name that is broken.
bool leaves_root(const std::string& problem) {
  return problem == "is an absolute path" || problem == "leaves its root with '..'";
}

}  // namespace

void set_allow_outside_root(bool allow) { g_allow_outside_root = allow; }
bool allow_outside_root() { return g_allow_outside_root; }

void check_image_names(const PlaceDataset& d, const std::string& what, bool allow_empty) {
  auto check = [&](const std::vector<std::string>& names, const std::string& root,
                   const char* side) {
    for (size_t i = 0; i < names.size(); ++i) {
      if (allow_empty && names[i].empty()) continue;
      const std::string problem = image_name_problem(names[i]);
      if (problem.empty()) continue;
      const bool outside = leaves_root(problem);
      if (outside && allow_outside_root()) continue;
      throw StunError(what + ": " + side + " image " + std::to_string(i + 1) + " '" + names[i] +
                      "' " + problem +
                      (outside ? " (root '" + (root.empty() ? std::string(".") : root) +
                                     "'); image names must lie inside their root folder "
                                     "(stun --allow-outside-root reads them anyway)"
                               : std::string()));
    }
  };
  check(d.db_images, d.db_root, "database");
  check(d.q_images, d.q_root, "query");
}

std::filesystem::path dataset_image_path(const std::string& root, const std::string& name) {
  const std::string problem = image_name_problem(name);
  if (!problem.empty() && !(leaves_root(problem) && allow_outside_root())) return {};
  if (root.empty()) return std::filesystem::path(name);
  return std::filesystem::path(root) / name;
}

void validate_dataset(const PlaceDataset& d, const std::string& what) {
  check_positions(d.utm_db, d.db_images, "database", "utm_db", what);
  check_positions(d.utm_q, d.q_images, "query", "utm_q", what);
  check_threshold(d.pos_dist_thr, "posDistThr", what);
  check_threshold(d.pos_dist_sq_thr, "posDistSqThr", what);
  check_threshold(d.non_triv_pos_dist_sq_thr, "nonTrivPosDistSqThr", what);
  validate_attributes(d, what);
}

void validate_attributes(const PlaceDataset& d, const std::string& what) {
  check_attributes(d.q_attributes, d.q_images.size(), "query", what);
  check_attributes(d.db_attributes, d.db_images.size(), "database", what);
}

namespace {

void drop_side(std::vector<std::string>& names, MatrixD& utm, std::vector<Attribute>& attributes,
               const std::vector<bool>& gone) {
  auto dropped = [&](size_t i) { return i < gone.size() && gone[i]; };
  std::vector<std::string> kept_names;
  std::vector<double> kept_utm;
  for (size_t i = 0; i < names.size(); ++i) {
    if (dropped(i)) continue;
    kept_names.push_back(names[i]);
    if (utm.cols == 2 && int64_t(i) < utm.rows) {
      kept_utm.push_back(utm(int64_t(i), 0));
      kept_utm.push_back(utm(int64_t(i), 1));
    }
  }
  for (Attribute& a : attributes) {
    std::vector<double> n;
    std::vector<std::string> l;
    for (size_t i = 0; i < a.size(); ++i) {
      if (dropped(i)) continue;
      if (a.is_text()) {
        l.push_back(a.labels[i]);
      } else {
        n.push_back(a.numbers[i]);
      }
    }
    a.numbers = std::move(n);
    a.labels = std::move(l);
  }
  MatrixD m(int64_t(kept_utm.size() / 2), 2);
  std::copy(kept_utm.begin(), kept_utm.end(), m.data.begin());
  names = std::move(kept_names);
  utm = std::move(m);
}

}  // namespace

void drop_images(PlaceDataset& d, const std::vector<bool>& drop_db,
                 const std::vector<bool>& drop_q) {
  drop_side(d.db_images, d.utm_db, d.db_attributes, drop_db);
  drop_side(d.q_images, d.utm_q, d.q_attributes, drop_q);
}

}  // namespace stun
