#include <cmath>
#include <set>
#include <sstream>

#include "core/io/run_file_internal.h"
#include "core/util/error.h"

namespace stun::run_file {

std::string method_path(const MethodRecord& m) { return "/methods/" + m.name; }

MethodRecord without_arrays(const MethodRecord& m) {
  MethodRecord r;
  r.name = m.name;
  r.kind = m.kind;
  r.backbone = m.backbone;
  r.loss = m.loss;
  r.checkpoint = m.checkpoint;
  r.notes = m.notes;
  r.warning = m.warning;
  r.input_size = m.input_size;
  r.dim = m.dim;
  r.sigma_dim = m.sigma_dim;
  r.base = m.base;
  r.reranked_k = m.reranked_k;
  r.q_u = m.q_u;
  return r;
}

bool valid_link_name(const std::string& s) {
  return !s.empty() && s != "." && s.find('/') == std::string::npos &&
         s.find('\0') == std::string::npos;
}

bool valid_utf8(const std::string& s) {
  const auto* p = reinterpret_cast<const unsigned char*>(s.data());
  const auto* end = p + s.size();
  while (p < end) {
    unsigned c = *p;
    if (c == 0) return false;
    if (c < 0x80) {
      ++p;
      continue;
    }
    int n;
    unsigned cp;
    if ((c & 0xE0) == 0xC0) {
      n = 1;
      cp = c & 0x1F;
    } else if ((c & 0xF0) == 0xE0) {
      n = 2;
      cp = c & 0x0F;
    } else if ((c & 0xF8) == 0xF0) {
      n = 3;
      cp = c & 0x07;
    } else {
      return false;
    }
    if (end - p <= n) return false;
    for (int i = 1; i <= n; ++i) {
      if ((p[i] & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (p[i] & 0x3F);
    }
    if ((n == 1 && cp < 0x80) || (n == 2 && cp < 0x800) || (n == 3 && cp < 0x10000) ||
        cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) {
      return false;
    }
    p += n + 1;
  }
  return true;
}

template <class T>
void check_storage(const Matrix<T>& m, const std::string& what, const std::string& where) {
  if (m.rows < 0 || m.cols < 0 || m.data.size() != size_t(m.rows) * size_t(m.cols)) {
    throw StunError(what + ": " + where + " holds " + std::to_string(m.data.size()) +
                    " values for shape " + m.shape());
  }
}

template <class T>
void check_finite(const Matrix<T>& m, const std::string& what, const std::string& where) {
  for (size_t i = 0; i < m.data.size(); ++i) {
    if (!std::isfinite(m.data[i])) {
      int64_t r = m.cols ? int64_t(i) / m.cols : 0;
      int64_t c = m.cols ? int64_t(i) % m.cols : 0;
      throw StunError(what + ": " + where + "[" + std::to_string(r) + "][" + std::to_string(c) +
                      "] is not finite");
    }
  }
}

// A variance is never negative (a zero is a point estimate).
void check_non_negative(const MatrixF& m, const std::string& what, const std::string& where) {
  for (size_t i = 0; i < m.data.size(); ++i) {
    if (m.data[i] < 0) {
      const int64_t r = m.cols ? int64_t(i) / m.cols : 0;
      const int64_t c = m.cols ? int64_t(i) % m.cols : 0;
      std::ostringstream v;
      v << m.data[i];
      throw StunError(what + ": " + where + "[" + std::to_string(r) + "][" + std::to_string(c) +
                      "] is " + v.str() + ": a variance cannot be negative");
    }
  }
}

void check_rows(const MatrixF& m, int64_t first_row, bool variance, const std::string& what,
                const std::string& where) {
  for (size_t i = 0; i < m.data.size(); ++i) {
    const float v = m.data[i];
    if (std::isfinite(v) && !(variance && v < 0)) continue;
    const int64_t r = first_row + (m.cols ? int64_t(i) / m.cols : 0);
    const int64_t c = m.cols ? int64_t(i) % m.cols : 0;
    const std::string at = where + "[" + std::to_string(r) + "][" + std::to_string(c) + "]";
    if (!std::isfinite(v)) throw StunError(what + ": " + at + " is not finite");
    std::ostringstream text;
    text << v;
    throw StunError(what + ": " + at + " is " + text.str() + ": a variance cannot be negative");
  }
}

void check_positive(double v, const std::string& what, const std::string& name) {
  if (!std::isfinite(v) || v <= 0) {
    std::ostringstream text;
    text << v;
    throw StunError(what + ": /dataset attribute '" + name + "' is " + text.str() +
                    ", expected a positive number");
  }
}

void check_dataset(const RunFile& run, const std::string& what) {
  const PlaceDataset& d = run.dataset;
  auto fail = [&](const std::string& msg) { throw StunError(what + ": " + msg); };
  check_image_names(d, what, /*allow_empty=*/true);
  check_storage(d.utm_db, what, "/dataset/db_utm");
  check_storage(d.utm_q, what, "/dataset/q_utm");
  if (d.utm_db.cols != 2 && d.utm_db.rows != 0) {
    fail("/dataset/db_utm has shape " + d.utm_db.shape() + ", expected " +
         std::to_string(d.utm_db.rows) + "x2");
  }
  if (d.utm_q.cols != 2 && d.utm_q.rows != 0) {
    fail("/dataset/q_utm has shape " + d.utm_q.shape() + ", expected " +
         std::to_string(d.utm_q.rows) + "x2");
  }
  if (int64_t(d.db_images.size()) != d.utm_db.rows) {
    fail("/dataset/db_image has " + std::to_string(d.db_images.size()) +
         " names but /dataset/db_utm has " + std::to_string(d.utm_db.rows) + " rows");
  }
  if (int64_t(d.q_images.size()) != d.utm_q.rows) {
    fail("/dataset/q_image has " + std::to_string(d.q_images.size()) +
         " names but /dataset/q_utm has " + std::to_string(d.utm_q.rows) + " rows");
  }
  check_finite(d.utm_db, what, "/dataset/db_utm");
  check_finite(d.utm_q, what, "/dataset/q_utm");
  validate_attributes(d, what);
  check_positive(run.radius_m, what, "radius_m");
  check_positive(d.pos_dist_thr, what, "pos_dist_thr");
  check_positive(d.pos_dist_sq_thr, what, "pos_dist_sq_thr");
  check_positive(d.non_triv_pos_dist_sq_thr, what, "non_triv_pos_dist_sq_thr");
}

void check_positives(const Positives& p, int64_t nq, int64_t ndb, const std::string& what) {
  const std::string off = "/dataset/positives/offsets";
  const std::string idx = "/dataset/positives/indices";
  auto fail = [&](const std::string& msg) { throw StunError(what + ": " + msg); };
  if (int64_t(p.offsets.size()) != nq + 1) {
    fail(off + " has " + std::to_string(p.offsets.size()) + " entries, expected " +
         std::to_string(nq + 1) + " (Nq + 1)");
  }
  if (p.offsets[0] != 0) fail(off + "[0] is " + std::to_string(p.offsets[0]) + ", expected 0");
  for (int64_t q = 0; q < nq; ++q) {
    if (p.offsets[size_t(q + 1)] < p.offsets[size_t(q)]) {
      fail(off + " decreases at query " + std::to_string(q) + " (" +
           std::to_string(p.offsets[size_t(q)]) + " then " +
           std::to_string(p.offsets[size_t(q + 1)]) + ")");
    }
  }
  if (p.offsets.back() != int64_t(p.indices.size())) {
    fail(off + " ends at " + std::to_string(p.offsets.back()) + " but " + idx + " has " +
         std::to_string(p.indices.size()) + " entries");
  }
  for (int64_t q = 0; q < nq; ++q) {
    for (int64_t i = p.offsets[size_t(q)]; i < p.offsets[size_t(q + 1)]; ++i) {
      int64_t v = p.indices[size_t(i)];
      if (v < 0 || v >= ndb) {
        fail(idx + "[" + std::to_string(i) + "] = " + std::to_string(v) + " (query " +
             std::to_string(q) + ") is out of range [0, " + std::to_string(ndb) + ")");
      }
      if (i > p.offsets[size_t(q)] && v <= p.indices[size_t(i - 1)]) {
        fail(idx + ": the positives of query " + std::to_string(q) + " do not ascend");
      }
    }
  }
}

// Whether a record holds only shapes (read with load_descriptors = false),
// perhaps with its query variances (load_query_variances).
bool descriptors_absent(const MethodRecord& m) {
  return m.db_mu.rows == 0 && m.db_mu.cols == 0 && m.q_mu.rows == 0 && m.q_mu.cols == 0 &&
         m.db_sigma_sq.rows == 0 && m.db_sigma_sq.cols == 0 && m.dim > 0;
}

namespace {

// Throws the StunError of a failed method check, "what: msg".
[[noreturn]] void fail(const std::string& what, const std::string& msg) {
  throw StunError(what + ": " + msg);
}

// A derived method's uncertainties and base, or a stored method's kind.
void check_method_kind(const MethodRecord& m, int64_t nq, const std::string& mp,
                       const std::string& what) {
  if (m.is_derived()) {
    if (int64_t(m.q_u.size()) != nq) {
      fail(what, mp + ": a derived method holds " + std::to_string(m.q_u.size()) +
                     " uncertainties, expected one per query (" + std::to_string(nq) +
                     "); derived methods are computed when a run is opened and never stored in a "
                     "file");
    }
    for (size_t q = 0; q < m.q_u.size(); ++q) {
      if (!std::isfinite(m.q_u[q]))
        fail(what,
             mp + ": the derived uncertainty of query " + std::to_string(q) + " is not finite");
    }
    if (m.base.empty()) fail(what, mp + ": a derived method names no base method");
  } else if (std::find(std::begin(kKinds), std::end(kKinds), m.kind) == std::end(kKinds)) {
    fail(what, mp + ": kind '" + m.kind +
                   "' is not one of stun, teacher, mc_dropout, pfe, pfe_mls, btl, external");
  }
}

// A record read without descriptors: sigma_dim, and the query variances if it kept them.
void check_shapes_only(const MethodRecord& m, int64_t nq, const std::string& mp,
                       const std::string& what) {
  if (m.sigma_dim < 0) fail(what, mp + ": sigma_dim is negative");
  if (!m.q_sigma_sq.empty()) {
    if (m.q_sigma_sq.rows != nq || m.q_sigma_sq.cols != m.sigma_dim) {
      fail(what, mp + "/q_sigma_sq has shape " + m.q_sigma_sq.shape() + ", expected " +
                     std::to_string(nq) + "x" + std::to_string(m.sigma_dim) + " (sigma_dim)");
    }
    check_finite(m.q_sigma_sq, what, mp + "/q_sigma_sq");
    check_non_negative(m.q_sigma_sq, what, mp + "/q_sigma_sq");
  } else if (m.q_sigma_sq.rows != 0 || m.q_sigma_sq.cols != 0) {
    fail(what, mp + "/q_sigma_sq has shape " + m.q_sigma_sq.shape() +
                   " in a record read without descriptors");
  }
}

// The shapes of the database and query variances, and sigma_dim against them.
void check_variance_shapes(const MethodRecord& m, int64_t nq, int64_t ndb, const std::string& mp,
                           const std::string& what) {
  // The query variances carry the per-query uncertainty; the database's are
  // optional (only MLS re-ranking needs them) but must match when present.
  const int64_t ds = m.q_sigma_sq.cols;
  if (ds > 0) {
    if (m.db_sigma_sq.cols != 0 && m.db_sigma_sq.rows != ndb) {
      fail(what, mp + "/db_sigma_sq has shape " + m.db_sigma_sq.shape() + ", expected " +
                     std::to_string(ndb) + "xDs");
    }
    if (m.q_sigma_sq.rows != nq ||
        (m.db_sigma_sq.cols != 0 && m.db_sigma_sq.cols != m.q_sigma_sq.cols)) {
      fail(what, mp + "/q_sigma_sq has shape " + m.q_sigma_sq.shape() + ", expected " +
                     std::to_string(nq) + "x" +
                     (m.db_sigma_sq.cols != 0
                          ? std::to_string(m.db_sigma_sq.cols) + " (Ds of db_sigma_sq)"
                          : std::string("Ds")));
    }
    if (m.db_sigma_sq.cols == 0 && m.db_sigma_sq.rows != 0 && m.db_sigma_sq.rows != ndb) {
      fail(what, mp + "/db_sigma_sq has shape " + m.db_sigma_sq.shape() + ", expected " +
                     std::to_string(ndb) + "x0 for query-only variances");
    }
  } else if (m.db_sigma_sq.cols != 0) {
    fail(what, mp + "/db_sigma_sq has shape " + m.db_sigma_sq.shape() +
                   " but q_sigma_sq has no columns: database variances need query variances "
                   "(the per-query uncertainty comes from them)");
  } else if ((m.db_sigma_sq.rows != 0 && m.db_sigma_sq.rows != ndb) ||
             (m.q_sigma_sq.rows != 0 && m.q_sigma_sq.rows != nq)) {
    fail(what, mp + ": sigma_sq has shapes " + m.db_sigma_sq.shape() + " and " +
                   m.q_sigma_sq.shape() + ", expected " + std::to_string(ndb) + "x0 and " +
                   std::to_string(nq) + "x0 for Ds = 0");
  }
  if (m.sigma_dim != 0 && m.sigma_dim != ds) {
    fail(what, mp + ": sigma_dim is " + std::to_string(m.sigma_dim) +
                   " but the variances have Ds = " + std::to_string(ds));
  }
}

// A record with descriptors: shapes, dim, variance shapes, then finite and non-negative values.
void check_descriptors(const MethodRecord& m, int64_t nq, int64_t ndb, const std::string& mp,
                       const std::string& what) {
  const int64_t d = m.db_mu.cols;
  if (m.db_mu.rows != ndb || d < 1) {
    fail(what, mp + "/db_mu has shape " + m.db_mu.shape() + ", expected " + std::to_string(ndb) +
                   "xD (D >= 1)");
  }
  if (m.q_mu.rows != nq || m.q_mu.cols != d) {
    fail(what, mp + "/q_mu has shape " + m.q_mu.shape() + ", expected " + std::to_string(nq) + "x" +
                   std::to_string(d) + " (D of db_mu)");
  }
  if (m.dim != 0 && m.dim != d) {
    fail(what, mp + ": dim is " + std::to_string(m.dim) +
                   " but the descriptors have D = " + std::to_string(d));
  }
  check_variance_shapes(m, nq, ndb, mp, what);
  check_finite(m.db_mu, what, mp + "/db_mu");
  check_finite(m.q_mu, what, mp + "/q_mu");
  check_finite(m.db_sigma_sq, what, mp + "/db_sigma_sq");
  check_finite(m.q_sigma_sq, what, mp + "/q_sigma_sq");
  check_non_negative(m.db_sigma_sq, what, mp + "/db_sigma_sq");
  check_non_negative(m.q_sigma_sq, what, mp + "/q_sigma_sq");
}

// The retrieval: preds' shape and range, dists' shape, and no NaN distance.
void check_retrieval(const MethodRecord& m, int64_t nq, int64_t ndb, const std::string& mp,
                     const std::string& what) {
  const MatrixI64& preds = m.retrieval.preds;
  const MatrixF& dists = m.retrieval.dists;
  if (preds.rows != nq) {
    fail(what,
         mp + "/preds has shape " + preds.shape() + ", expected " + std::to_string(nq) + "xK");
  }
  if (preds.cols > ndb) {
    fail(what, mp + "/preds has K = " + std::to_string(preds.cols) +
                   " columns but the database has " + std::to_string(ndb) + " images");
  }
  if (dists.rows != preds.rows || dists.cols != preds.cols) {
    fail(what, mp + "/dists has shape " + dists.shape() + ", expected " + preds.shape() +
                   " (the shape of preds)");
  }
  for (int64_t q = 0; q < preds.rows; ++q) {
    const int64_t* row = preds.row(q);
    for (int64_t k = 0; k < preds.cols; ++k) {
      if (row[k] < 0 || row[k] >= ndb) {
        fail(what, mp + "/preds[" + std::to_string(q) + "][" + std::to_string(k) +
                       "] = " + std::to_string(row[k]) + " is out of range [0, " +
                       std::to_string(ndb) + ")");
      }
    }
  }
  // Distances may be infinite (an -MLS score can overflow), never NaN.
  for (size_t i = 0; i < dists.data.size(); ++i) {
    if (std::isnan(dists.data[i])) {
      fail(what, mp + "/dists[" + std::to_string(int64_t(i) / dists.cols) + "][" +
                     std::to_string(int64_t(i) % dists.cols) + "] is NaN");
    }
  }
}

}  // namespace

void check_method(const MethodRecord& m, int64_t nq, int64_t ndb, const std::string& what) {
  const std::string mp = method_path(m);
  check_method_kind(m, nq, mp, what);
  if (m.input_size < 0) fail(what, mp + ": input_size is negative");
  check_storage(m.db_mu, what, mp + "/db_mu");
  check_storage(m.q_mu, what, mp + "/q_mu");
  check_storage(m.db_sigma_sq, what, mp + "/db_sigma_sq");
  check_storage(m.q_sigma_sq, what, mp + "/q_sigma_sq");
  check_storage(m.retrieval.preds, what, mp + "/preds");
  check_storage(m.retrieval.dists, what, mp + "/dists");
  if (descriptors_absent(m))
    check_shapes_only(m, nq, mp, what);
  else
    check_descriptors(m, nq, ndb, mp, what);
  check_retrieval(m, nq, ndb, mp, what);
}

void check_training(const TrainingCurves& t, const std::string& what) {
  const std::string tp = "/training/" + t.name;
  std::set<std::string> seen;
  for (const auto& [name, values] : t.series) {
    if (!valid_link_name(name)) {
      throw StunError(what + ": " + tp + ": series name '" + name + "' is empty or contains '/'");
    }
    if (!seen.insert(name).second) {
      throw StunError(what + ": " + tp + ": series '" + name + "' appears twice");
    }
    const auto& first = t.series.front();
    if (values.size() != first.second.size()) {
      throw StunError(what + ": " + tp + "/" + name + " has " + std::to_string(values.size()) +
                      " values, expected " + std::to_string(first.second.size()) + " (as " + tp +
                      "/" + first.first + ")");
    }
  }
}

// Text the writer stores must be UTF-8 without NUL (h5py decodes it as str).
void check_text(const std::string& s, const std::string& what, const std::string& where) {
  if (!valid_utf8(s)) throw StunError(what + ": " + where + " is not valid UTF-8 text");
}

void check_verification(const VerificationRecord& v, const MethodRecord* m, int64_t k, int64_t nq,
                        const std::string& what) {
  const std::string vp = "/verification/" + v.method;
  if (!m) throw StunError(what + ": " + vp + " verifies a method the run does not hold");
  if (m->is_derived())
    throw StunError(what + ": " + vp + " verifies a derived method; verify its base instead");
  if (v.inliers.rows != nq || v.inliers.cols < 1 || v.inliers.cols > k) {
    throw StunError(what + ": " + vp + "/inliers has shape " + v.inliers.shape() + ", expected " +
                    std::to_string(nq) + "xk with 1 <= k <= " + std::to_string(k) +
                    " (the method's retrieval depth)");
  }
  for (int64_t q = 0; q < v.inliers.rows; ++q) {
    for (int64_t j = 0; j < v.inliers.cols; ++j) {
      if (v.inliers(q, j) < -1) {
        throw StunError(what + ": " + vp + "/inliers[" + std::to_string(q) + "][" +
                        std::to_string(j) + "] is " + std::to_string(v.inliers(q, j)) +
                        ", expected a count (or -1 for a pair with an image missing)");
      }
    }
  }
  check_text(v.method, what, vp + " (its name)");
  check_text(v.features, what, vp + " attribute 'features'");
  check_text(v.matching, what, vp + " attribute 'matching'");
  check_text(v.created, what, vp + " attribute 'created'");
}

void check_all_text(const RunFile& run, const std::string& what) {
  const PlaceDataset& d = run.dataset;
  check_text(run.created, what, "attribute 'created'");
  check_text(run.tool, what, "attribute 'tool'");
  check_text(d.name, what, "/dataset attribute 'name'");
  check_text(d.split, what, "/dataset attribute 'split'");
  check_text(d.db_root, what, "/dataset attribute 'db_root'");
  check_text(d.q_root, what, "/dataset attribute 'q_root'");
  for (size_t i = 0; i < d.db_images.size(); ++i) {
    check_text(d.db_images[i], what, "/dataset/db_image[" + std::to_string(i) + "]");
  }
  for (size_t i = 0; i < d.q_images.size(); ++i) {
    check_text(d.q_images[i], what, "/dataset/q_image[" + std::to_string(i) + "]");
  }
  for (const auto* list : {&d.q_attributes, &d.db_attributes}) {
    const std::string gp =
        list == &d.q_attributes ? "/dataset/q_attributes/" : "/dataset/db_attributes/";
    for (const Attribute& a : *list) {
      if (!valid_link_name(a.name)) {
        throw StunError(what + ": attribute name '" + a.name + "' is empty or contains '/'");
      }
      check_text(a.name, what, gp + a.name);
      for (size_t i = 0; i < a.labels.size(); ++i) {
        check_text(a.labels[i], what, gp + a.name + "[" + std::to_string(i) + "]");
      }
    }
  }
  for (const MethodRecord& m : run.methods) {
    const std::string mp = method_path(m);
    check_text(m.name, what, "method name '" + m.name + "'");
    check_text(m.backbone, what, mp + " attribute 'backbone'");
    check_text(m.loss, what, mp + " attribute 'loss'");
    check_text(m.checkpoint, what, mp + " attribute 'checkpoint'");
    check_text(m.notes, what, mp + " attribute 'notes'");
    check_text(m.warning, what, mp + " attribute 'warning'");
  }
  for (const TrainingCurves& t : run.training) {
    check_text(t.name, what, "training name '" + t.name + "'");
    for (const auto& s : t.series) check_text(s.first, what, "/training/" + t.name + "/" + s.first);
  }
}

}  // namespace stun::run_file
