#include "core/io/run_file.h"

#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <limits>
#include <new>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include "core/util/atomic_file.h"
#include "core/util/error.h"

#ifndef STUN_VERSION
#define STUN_VERSION "0.1.0"
#endif

namespace stun {
namespace {

namespace fs = std::filesystem;

constexpr char kFormat[] = "stun-run";
constexpr int64_t kVersion = 1;
const char* const kKinds[] = {"stun", "teacher", "mc_dropout", "pfe", "pfe_mls", "btl", "external"};

// Arrays whose element count exceeds this are treated as damage, not data.
constexpr hsize_t kMaxElements = hsize_t(1) << 40;

// ---------------------------------------------------------------------------
// HDF5 plumbing

// Owns one HDF5 identifier and closes it with the matching H5*close, so no
// handle leaks when an exception unwinds.
class Hid {
 public:
  using Closer = herr_t (*)(hid_t);

  Hid() = default;
  Hid(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  Hid(const Hid&) = delete;
  Hid& operator=(const Hid&) = delete;
  Hid(Hid&& o) noexcept : id_(o.id_), closer_(o.closer_) { o.id_ = H5I_INVALID_HID; }
  Hid& operator=(Hid&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = o.id_;
      closer_ = o.closer_;
      o.id_ = H5I_INVALID_HID;
    }
    return *this;
  }
  ~Hid() { reset(); }

  hid_t get() const { return id_; }
  explicit operator bool() const { return id_ >= 0; }

  // Closes now and reports whether HDF5 succeeded (the file's final flush).
  bool close() {
    herr_t r = 0;
    if (id_ >= 0 && closer_) r = closer_(id_);
    id_ = H5I_INVALID_HID;
    return r >= 0;
  }

 private:
  void reset() {
    if (id_ >= 0 && closer_) closer_(id_);
    id_ = H5I_INVALID_HID;
  }

  hid_t id_ = H5I_INVALID_HID;
  Closer closer_ = nullptr;
};

// Turns off HDF5's printing of its error stack for the current thread while
// alive, so a damaged file produces our message only; restores it after.
class QuietHdf5 {
 public:
  QuietHdf5() {
    H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietHdf5() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }
  QuietHdf5(const QuietHdf5&) = delete;
  QuietHdf5& operator=(const QuietHdf5&) = delete;

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
};

// The innermost description on HDF5's error stack (what actually went
// wrong), then clears the stack.
std::string hdf5_detail() {
  std::string out;
  H5Ewalk2(
      H5E_DEFAULT, H5E_WALK_UPWARD,
      [](unsigned, const H5E_error2_t* e, void* data) -> herr_t {
        auto* s = static_cast<std::string*>(data);
        if (s->empty() && e && e->desc && *e->desc) *s = e->desc;
        return 0;
      },
      &out);
  H5Eclear2(H5E_DEFAULT);
  return out;
}

std::string with_detail(const std::string& msg) {
  std::string d = hdf5_detail();
  return d.empty() ? msg : msg + " (" + d + ")";
}

std::string shape_text(const std::vector<hsize_t>& dims) {
  if (dims.empty()) return "scalar";
  std::string s;
  for (size_t i = 0; i < dims.size(); ++i) {
    if (i) s += "x";
    s += std::to_string(dims[i]);
  }
  return s;
}

std::string class_text(H5T_class_t c) {
  switch (c) {
    case H5T_INTEGER:
      return "integer";
    case H5T_FLOAT:
      return "float";
    case H5T_STRING:
      return "string";
    case H5T_COMPOUND:
      return "compound";
    case H5T_ENUM:
      return "enum";
    case H5T_ARRAY:
      return "array";
    case H5T_VLEN:
      return "vlen";
    default:
      return "unsupported";
  }
}

// Variable-length string type in the given character set.
Hid vlen_string_type(H5T_cset_t cset) {
  Hid t(H5Tcopy(H5T_C_S1), H5Tclose);
  STUN_CHECK(bool(t), "H5Tcopy failed");
  STUN_CHECK(H5Tset_size(t.get(), H5T_VARIABLE) >= 0, "H5Tset_size failed");
  STUN_CHECK(H5Tset_cset(t.get(), cset) >= 0, "H5Tset_cset failed");
  return t;
}

herr_t reclaim_vlen(hid_t type, hid_t space, void* buf) {
#if H5_VERSION_GE(1, 12, 0)
  return H5Treclaim(type, space, H5P_DEFAULT, buf);
#else
  return H5Dvlen_reclaim(type, space, H5P_DEFAULT, buf);
#endif
}

// Bytes of a fixed-length HDF5 string up to its padding.
std::string fixed_string(const char* p, size_t size, H5T_str_t pad) {
  size_t n = 0;
  while (n < size && p[n] != '\0') ++n;
  if (pad == H5T_STR_SPACEPAD) {
    while (n > 0 && p[n - 1] == ' ') --n;
  }
  return std::string(p, n);
}

// ---------------------------------------------------------------------------
// In-memory checks shared by writer and reader

std::string method_path(const MethodRecord& m) { return "/methods/" + m.name; }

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

// Whether a record holds only shapes (read with load_descriptors = false).
bool descriptors_absent(const MethodRecord& m) {
  return m.db_mu.rows == 0 && m.db_mu.cols == 0 && m.q_mu.rows == 0 && m.q_mu.cols == 0 &&
         m.db_sigma_sq.rows == 0 && m.db_sigma_sq.cols == 0 && m.q_sigma_sq.rows == 0 &&
         m.q_sigma_sq.cols == 0 && m.dim > 0;
}

void check_method(const MethodRecord& m, int64_t nq, int64_t ndb, const std::string& what) {
  const std::string mp = method_path(m);
  auto fail = [&](const std::string& msg) { throw StunError(what + ": " + msg); };
  if (std::find(std::begin(kKinds), std::end(kKinds), m.kind) == std::end(kKinds)) {
    fail(mp + ": kind '" + m.kind +
         "' is not one of stun, teacher, mc_dropout, pfe, pfe_mls, btl, external");
  }
  if (m.input_size < 0) fail(mp + ": input_size is negative");
  check_storage(m.db_mu, what, mp + "/db_mu");
  check_storage(m.q_mu, what, mp + "/q_mu");
  check_storage(m.db_sigma_sq, what, mp + "/db_sigma_sq");
  check_storage(m.q_sigma_sq, what, mp + "/q_sigma_sq");
  check_storage(m.retrieval.preds, what, mp + "/preds");
  check_storage(m.retrieval.dists, what, mp + "/dists");

  if (descriptors_absent(m)) {
    if (m.sigma_dim < 0) fail(mp + ": sigma_dim is negative");
  } else {
    const int64_t d = m.db_mu.cols;
    if (m.db_mu.rows != ndb || d < 1) {
      fail(mp + "/db_mu has shape " + m.db_mu.shape() + ", expected " + std::to_string(ndb) +
           "xD (D >= 1)");
    }
    if (m.q_mu.rows != nq || m.q_mu.cols != d) {
      fail(mp + "/q_mu has shape " + m.q_mu.shape() + ", expected " + std::to_string(nq) + "x" +
           std::to_string(d) + " (D of db_mu)");
    }
    if (m.dim != 0 && m.dim != d) {
      fail(mp + ": dim is " + std::to_string(m.dim) +
           " but the descriptors have D = " + std::to_string(d));
    }
    const int64_t ds = m.db_sigma_sq.cols;
    if (ds > 0) {
      if (m.db_sigma_sq.rows != ndb) {
        fail(mp + "/db_sigma_sq has shape " + m.db_sigma_sq.shape() + ", expected " +
             std::to_string(ndb) + "xDs");
      }
      if (m.q_sigma_sq.rows != nq || m.q_sigma_sq.cols != ds) {
        fail(mp + "/q_sigma_sq has shape " + m.q_sigma_sq.shape() + ", expected " +
             std::to_string(nq) + "x" + std::to_string(ds) + " (Ds of db_sigma_sq)");
      }
    } else if (m.q_sigma_sq.cols != 0) {
      fail(mp + "/q_sigma_sq has shape " + m.q_sigma_sq.shape() +
           " but db_sigma_sq has no columns (Ds must agree)");
    } else if ((m.db_sigma_sq.rows != 0 && m.db_sigma_sq.rows != ndb) ||
               (m.q_sigma_sq.rows != 0 && m.q_sigma_sq.rows != nq)) {
      fail(mp + ": sigma_sq has shapes " + m.db_sigma_sq.shape() + " and " + m.q_sigma_sq.shape() +
           ", expected " + std::to_string(ndb) + "x0 and " + std::to_string(nq) + "x0 for Ds = 0");
    }
    if (m.sigma_dim != 0 && m.sigma_dim != ds) {
      fail(mp + ": sigma_dim is " + std::to_string(m.sigma_dim) +
           " but the variances have Ds = " + std::to_string(ds));
    }
    check_finite(m.db_mu, what, mp + "/db_mu");
    check_finite(m.q_mu, what, mp + "/q_mu");
    check_finite(m.db_sigma_sq, what, mp + "/db_sigma_sq");
    check_finite(m.q_sigma_sq, what, mp + "/q_sigma_sq");
  }

  const MatrixI64& preds = m.retrieval.preds;
  const MatrixF& dists = m.retrieval.dists;
  if (preds.rows != nq) {
    fail(mp + "/preds has shape " + preds.shape() + ", expected " + std::to_string(nq) + "xK");
  }
  if (preds.cols > ndb) {
    fail(mp + "/preds has K = " + std::to_string(preds.cols) + " columns but the database has " +
         std::to_string(ndb) + " images");
  }
  if (dists.rows != preds.rows || dists.cols != preds.cols) {
    fail(mp + "/dists has shape " + dists.shape() + ", expected " + preds.shape() +
         " (the shape of preds)");
  }
  for (int64_t q = 0; q < preds.rows; ++q) {
    const int64_t* row = preds.row(q);
    for (int64_t k = 0; k < preds.cols; ++k) {
      if (row[k] < 0 || row[k] >= ndb) {
        fail(mp + "/preds[" + std::to_string(q) + "][" + std::to_string(k) +
             "] = " + std::to_string(row[k]) + " is out of range [0, " + std::to_string(ndb) + ")");
      }
    }
  }
  // Distances may be infinite (an -MLS score can overflow), never NaN.
  for (size_t i = 0; i < dists.data.size(); ++i) {
    if (std::isnan(dists.data[i])) {
      fail(mp + "/dists[" + std::to_string(int64_t(i) / dists.cols) + "][" +
           std::to_string(int64_t(i) % dists.cols) + "] is NaN");
    }
  }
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

std::string utc_now_iso8601() {
  std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// ---------------------------------------------------------------------------
// Writer

class RunWriter {
 public:
  // `target` names the file in messages; the data goes to `tmp`.
  RunWriter(const fs::path& target, const fs::path& tmp) : target_(target.string()) {
    Hid fcpl(H5Pcreate(H5P_FILE_CREATE), H5Pclose);
    Hid fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
    need(fcpl && fapl, "file");
    // Links in creation order, so h5py lists /dataset, /methods, /training
    // and the methods as they were written.
    need(H5Pset_link_creation_order(fcpl.get(), H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED) >= 0,
         "file");
    // The 1.8 file format: readable by every HDF5 in use (h5py, MATLAB).
    need(H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V18, H5F_LIBVER_V18) >= 0, "file");
    file_ = Hid(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, fcpl.get(), fapl.get()), H5Fclose);
    need(bool(file_), "file");
    lcpl_ = Hid(H5Pcreate(H5P_LINK_CREATE), H5Pclose);
    need(lcpl_ && H5Pset_char_encoding(lcpl_.get(), H5T_CSET_UTF8) >= 0, "file");
    text_ = vlen_string_type(H5T_CSET_UTF8);
  }

  void write(const RunFile& run) {
    const hid_t root = file_.get();
    attr_text(root, "format", kFormat, "/");
    attr_int(root, "version", kVersion, "/");
    attr_text(root, "created", run.created.empty() ? utc_now_iso8601() : run.created, "/");
    attr_text(root, "tool",
              run.tool.empty() ? std::string("stun-studio ") + STUN_VERSION : run.tool, "/");
    write_dataset(run);
    write_methods(run);
    write_training(run);
    need(H5Fflush(file_.get(), H5F_SCOPE_GLOBAL) >= 0, "file");
    need(file_.close(), "file");
  }

 private:
  void need(bool ok, const std::string& where) const {
    if (!ok) throw StunError(with_detail(target_ + ": cannot write " + where));
  }

  // A group whose members are tracked in creation order, so h5py lists them
  // as written.
  Hid group(hid_t parent, const std::string& name, const std::string& path) {
    Hid gcpl(H5Pcreate(H5P_GROUP_CREATE), H5Pclose);
    need(gcpl && H5Pset_link_creation_order(gcpl.get(),
                                            H5P_CRT_ORDER_TRACKED | H5P_CRT_ORDER_INDEXED) >= 0,
         path);
    Hid g(H5Gcreate2(parent, name.c_str(), lcpl_.get(), gcpl.get(), H5P_DEFAULT), H5Gclose);
    need(bool(g), path);
    return g;
  }

  void attr(hid_t obj, const char* name, hid_t file_type, hid_t mem_type, const void* value,
            const std::string& path) {
    const std::string where = "attribute '" + std::string(name) + "' of " + path;
    Hid space(H5Screate(H5S_SCALAR), H5Sclose);
    need(bool(space), where);
    Hid a(H5Acreate2(obj, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    need(a && H5Awrite(a.get(), mem_type, value) >= 0, where);
  }
  void attr_text(hid_t obj, const char* name, const std::string& value, const std::string& path) {
    const char* p = value.c_str();
    attr(obj, name, text_.get(), text_.get(), &p, path);
  }
  void attr_int(hid_t obj, const char* name, int64_t value, const std::string& path) {
    attr(obj, name, H5T_STD_I64LE, H5T_NATIVE_INT64, &value, path);
  }
  void attr_double(hid_t obj, const char* name, double value, const std::string& path) {
    attr(obj, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &value, path);
  }

  // One contiguous, uncompressed dataset written with a single H5Dwrite.
  void array(hid_t parent, const std::string& name, const std::string& path, hid_t file_type,
             hid_t mem_type, const std::vector<hsize_t>& dims, const void* data) {
    Hid space(H5Screate_simple(int(dims.size()), dims.data(), nullptr), H5Sclose);
    Hid dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
    need(space && dcpl, path);
    need(H5Pset_layout(dcpl.get(), H5D_CONTIGUOUS) >= 0, path);
    // Every element is written below, so skip the fill (not allowed for
    // variable-length strings).
    if (H5Tget_class(file_type) != H5T_STRING) {
      need(H5Pset_fill_time(dcpl.get(), H5D_FILL_TIME_NEVER) >= 0, path);
    }
    Hid ds(H5Dcreate2(parent, name.c_str(), file_type, space.get(), lcpl_.get(), dcpl.get(),
                      H5P_DEFAULT),
           H5Dclose);
    need(bool(ds), path);
    hsize_t n = 1;
    for (hsize_t d : dims) n *= d;
    if (n > 0) {
      need(H5Dwrite(ds.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) >= 0, path);
    }
    need(ds.close(), path);
  }

  void matrix(hid_t parent, const std::string& name, const std::string& path, const MatrixF& m) {
    array(parent, name, path, H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, {hsize_t(m.rows), hsize_t(m.cols)},
          m.data.data());
  }
  void matrix(hid_t parent, const std::string& name, const std::string& path, const MatrixD& m,
              int64_t cols) {
    array(parent, name, path, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {hsize_t(m.rows), hsize_t(cols)},
          m.data.data());
  }
  void matrix(hid_t parent, const std::string& name, const std::string& path, const MatrixI64& m) {
    array(parent, name, path, H5T_STD_I64LE, H5T_NATIVE_INT64, {hsize_t(m.rows), hsize_t(m.cols)},
          m.data.data());
  }
  void vector_i64(hid_t parent, const std::string& name, const std::string& path,
                  const std::vector<int64_t>& v) {
    array(parent, name, path, H5T_STD_I64LE, H5T_NATIVE_INT64, {hsize_t(v.size())}, v.data());
  }
  void vector_f64(hid_t parent, const std::string& name, const std::string& path,
                  const std::vector<double>& v) {
    array(parent, name, path, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {hsize_t(v.size())}, v.data());
  }
  void strings(hid_t parent, const std::string& name, const std::string& path,
               const std::vector<std::string>& v) {
    std::vector<const char*> ptrs(v.size());
    for (size_t i = 0; i < v.size(); ++i) ptrs[i] = v[i].c_str();
    array(parent, name, path, text_.get(), text_.get(), {hsize_t(v.size())}, ptrs.data());
  }

  void write_dataset(const RunFile& run) {
    const PlaceDataset& d = run.dataset;
    Hid g = group(file_.get(), "dataset", "/dataset");
    const hid_t gid = g.get();
    attr_text(gid, "name", d.name, "/dataset");
    attr_text(gid, "split", d.split, "/dataset");
    attr_text(gid, "db_root", d.db_root, "/dataset");
    attr_text(gid, "q_root", d.q_root, "/dataset");
    attr_double(gid, "radius_m", run.radius_m, "/dataset");
    attr_double(gid, "pos_dist_thr", d.pos_dist_thr, "/dataset");
    attr_double(gid, "pos_dist_sq_thr", d.pos_dist_sq_thr, "/dataset");
    attr_double(gid, "non_triv_pos_dist_sq_thr", d.non_triv_pos_dist_sq_thr, "/dataset");
    strings(gid, "db_image", "/dataset/db_image", d.db_images);
    matrix(gid, "db_utm", "/dataset/db_utm", d.utm_db, 2);
    strings(gid, "q_image", "/dataset/q_image", d.q_images);
    matrix(gid, "q_utm", "/dataset/q_utm", d.utm_q, 2);
    Hid p = group(gid, "positives", "/dataset/positives");
    vector_i64(p.get(), "offsets", "/dataset/positives/offsets", run.positives.offsets);
    vector_i64(p.get(), "indices", "/dataset/positives/indices", run.positives.indices);
  }

  void write_methods(const RunFile& run) {
    Hid methods = group(file_.get(), "methods", "/methods");
    for (size_t i = 0; i < run.methods.size(); ++i) {
      const MethodRecord& m = run.methods[i];
      const std::string mp = method_path(m);
      Hid g = group(methods.get(), m.name, mp);
      const hid_t gid = g.get();
      attr_text(gid, "kind", m.kind, mp);
      attr_text(gid, "backbone", m.backbone, mp);
      attr_text(gid, "loss", m.loss, mp);
      attr_text(gid, "checkpoint", m.checkpoint, mp);
      attr_int(gid, "input_size", m.input_size, mp);
      attr_text(gid, "notes", m.notes, mp);
      if (!m.warning.empty()) attr_text(gid, "warning", m.warning, mp);
      attr_int(gid, "order", int64_t(i), mp);
      matrix(gid, "db_mu", mp + "/db_mu", m.db_mu);
      matrix(gid, "q_mu", mp + "/q_mu", m.q_mu);
      if (m.db_sigma_sq.cols > 0) {
        matrix(gid, "db_sigma_sq", mp + "/db_sigma_sq", m.db_sigma_sq);
        matrix(gid, "q_sigma_sq", mp + "/q_sigma_sq", m.q_sigma_sq);
      }
      matrix(gid, "preds", mp + "/preds", m.retrieval.preds);
      matrix(gid, "dists", mp + "/dists", m.retrieval.dists);
    }
  }

  void write_training(const RunFile& run) {
    Hid training = group(file_.get(), "training", "/training");
    for (size_t i = 0; i < run.training.size(); ++i) {
      const TrainingCurves& t = run.training[i];
      const std::string tp = "/training/" + t.name;
      Hid g = group(training.get(), t.name, tp);
      attr_int(g.get(), "order", int64_t(i), tp);
      for (const auto& [name, values] : t.series) {
        vector_f64(g.get(), name, tp + "/" + name, values);
      }
    }
  }

  std::string target_;
  Hid file_, lcpl_, text_;
};

// ---------------------------------------------------------------------------
// Reader

// An open dataset with its path (for messages) and shape.
struct Array {
  Hid id;
  std::string path;
  std::vector<hsize_t> dims;

  hsize_t dim(size_t i) const { return dims[i]; }
};

class RunReader {
 public:
  RunReader(const fs::path& path, const RunReadOptions& opt) : file_(path.string()), opt_(opt) {
    std::error_code ec;
    if (!fs::exists(path, ec))
      fail("cannot open: " + std::make_error_code(std::errc::no_such_file_or_directory).message());
    if (fs::is_directory(path, ec)) fail("is a folder, not a run file");
    if (H5Fis_hdf5(path.c_str()) <= 0) fail("not an HDF5 file (or damaged)");
    id_ = Hid(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
    if (!id_) fail(with_detail("not an HDF5 file (or damaged)"));
  }

  // Throws unless the root attribute format is "stun-run".
  void check_format() {
    const hid_t root = id_.get();
    htri_t has = H5Aexists(root, "format");
    if (has < 0) fail(with_detail("cannot read the attributes of /"));
    if (has == 0) fail("not a STUN run file (attribute 'format' is missing)");
    std::optional<std::string> format;
    try {
      format = text_attr(root, "format", "/");
    } catch (const StunError&) {
      fail("not a STUN run file (attribute 'format' is not a string)");
    }
    if (*format != kFormat) {
      fail("not a STUN run file (attribute 'format' is '" + *format + "', expected '" + kFormat +
           "')");
    }
  }

  RunFile read() {
    check_format();
    RunFile run;
    const hid_t root = id_.get();
    std::optional<int64_t> version = int_attr(root, "version", "/");
    if (!version) fail("attribute 'version' is missing");
    if (*version > kVersion) {
      fail("run file version " + std::to_string(*version) +
           " is newer than this build of STUN Studio supports (version " +
           std::to_string(kVersion) + ")");
    }
    if (*version < 1) fail("attribute 'version' is " + std::to_string(*version) + ", expected 1");
    run.created = text_attr(root, "created", "/").value_or("");
    run.tool = text_attr(root, "tool", "/").value_or("");
    read_dataset(run);
    read_methods(run);
    read_training(run);
    validate_run(run, file_);
    return run;
  }

 private:
  [[noreturn]] void fail(const std::string& msg) const { throw StunError(file_ + ": " + msg); }

  static std::string attr_label(const char* name, const std::string& obj_path) {
    return "attribute '" + std::string(name) + "'" + (obj_path == "/" ? "" : " of " + obj_path);
  }

  bool has_link(hid_t parent, const std::string& name, const std::string& path) const {
    htri_t e = H5Lexists(parent, name.c_str(), H5P_DEFAULT);
    if (e < 0) fail(with_detail("cannot read " + path));
    return e > 0;
  }

  // Opens a child object of the expected type; "<path> is missing" if absent.
  Hid open(hid_t parent, const std::string& name, const std::string& path, H5I_type_t type) const {
    if (!has_link(parent, name, path)) fail(path + " is missing");
    Hid obj(H5Oopen(parent, name.c_str(), H5P_DEFAULT), H5Oclose);
    if (!obj) fail(with_detail("cannot open " + path));
    if (H5Iget_type(obj.get()) != type) {
      fail(path + " is not a " + std::string(type == H5I_GROUP ? "group" : "dataset"));
    }
    return obj;
  }
  Hid open_group(hid_t parent, const std::string& name, const std::string& path) const {
    return open(parent, name, path, H5I_GROUP);
  }

  // Opens a dataset, checks its type class, reads its shape.
  Array open_array(hid_t parent, const std::string& parent_path, const std::string& name,
                   H5T_class_t cls) const {
    Array a;
    a.path = parent_path + "/" + name;
    a.id = open(parent, name, a.path, H5I_DATASET);
    Hid type(H5Dget_type(a.id.get()), H5Tclose);
    if (!type) fail(with_detail("cannot read the type of " + a.path));
    H5T_class_t have = H5Tget_class(type.get());
    if (have != cls) {
      fail(a.path + " has type " + class_text(have) + ", expected " + class_text(cls));
    }
    Hid space(H5Dget_space(a.id.get()), H5Sclose);
    int rank = space ? H5Sget_simple_extent_ndims(space.get()) : -1;
    if (rank < 0) fail(with_detail("cannot read the shape of " + a.path));
    a.dims.resize(size_t(rank));
    if (rank > 0 && H5Sget_simple_extent_dims(space.get(), a.dims.data(), nullptr) < 0) {
      fail(with_detail("cannot read the shape of " + a.path));
    }
    hsize_t n = 1;
    for (hsize_t d : a.dims) {
      if (d != 0 && n > kMaxElements / d) fail(a.path + " has an impossible shape (damaged file)");
      n *= d;
    }
    return a;
  }

  // Throws "<path> has shape AxB, expected <text>" unless the shape matches;
  // -1 in `want` matches any extent.
  void expect_shape(const Array& a, const std::vector<int64_t>& want,
                    const std::string& text) const {
    bool ok = a.dims.size() == want.size();
    for (size_t i = 0; ok && i < want.size(); ++i) {
      ok = want[i] < 0 || int64_t(a.dims[i]) == want[i];
    }
    if (!ok) fail(a.path + " has shape " + shape_text(a.dims) + ", expected " + text);
  }

  void read_raw(const Array& a, hid_t mem_type, void* out, size_t count) const {
    if (count == 0) return;
    if (H5Dread(a.id.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out) < 0) {
      fail(with_detail("cannot read " + a.path));
    }
  }

  MatrixF read_f32(const Array& a) const {
    MatrixF m(int64_t(a.dim(0)), int64_t(a.dim(1)));
    read_raw(a, H5T_NATIVE_FLOAT, m.data.data(), m.data.size());
    return m;
  }
  MatrixD read_f64(const Array& a) const {
    MatrixD m(int64_t(a.dim(0)), int64_t(a.dim(1)));
    read_raw(a, H5T_NATIVE_DOUBLE, m.data.data(), m.data.size());
    return m;
  }
  MatrixI64 read_i64(const Array& a) const {
    MatrixI64 m(int64_t(a.dim(0)), int64_t(a.dim(1)));
    read_raw(a, H5T_NATIVE_INT64, m.data.data(), m.data.size());
    return m;
  }
  std::vector<int64_t> read_i64_vector(const Array& a) const {
    std::vector<int64_t> v(size_t(a.dim(0)));
    read_raw(a, H5T_NATIVE_INT64, v.data(), v.size());
    return v;
  }
  std::vector<double> read_f64_vector(const Array& a) const {
    std::vector<double> v(size_t(a.dim(0)));
    read_raw(a, H5T_NATIVE_DOUBLE, v.data(), v.size());
    return v;
  }

  // A 1-D string dataset, variable- or fixed-length (h5py writes either).
  std::vector<std::string> read_strings(const Array& a) const {
    const size_t n = size_t(a.dim(0));
    std::vector<std::string> out;
    if (n == 0) return out;
    Hid ftype(H5Dget_type(a.id.get()), H5Tclose);
    Hid space(H5Dget_space(a.id.get()), H5Sclose);
    if (!ftype || !space) fail(with_detail("cannot read " + a.path));
    const htri_t vlen = H5Tis_variable_str(ftype.get());
    const H5T_cset_t cset = H5Tget_cset(ftype.get());
    if (vlen < 0 || cset < 0) fail(with_detail("cannot read the type of " + a.path));
    out.reserve(n);
    if (vlen) {
      Hid mtype = vlen_string_type(cset);
      std::vector<char*> ptrs(n, nullptr);
      struct Reclaim {
        hid_t type, space;
        std::vector<char*>* ptrs;
        ~Reclaim() { reclaim_vlen(type, space, ptrs->data()); }
      };
      herr_t r = H5Dread(a.id.get(), mtype.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, ptrs.data());
      Reclaim reclaim{mtype.get(), space.get(), &ptrs};
      if (r < 0) fail(with_detail("cannot read " + a.path));
      for (char* p : ptrs) out.emplace_back(p ? p : "");
    } else {
      const size_t size = H5Tget_size(ftype.get());
      const H5T_str_t pad = H5Tget_strpad(ftype.get());
      if (size == 0) fail("cannot read the type of " + a.path);
      Hid mtype(H5Tcopy(ftype.get()), H5Tclose);
      std::vector<char> buf(n * size);
      read_raw(a, mtype.get(), buf.data(), n);
      for (size_t i = 0; i < n; ++i) out.push_back(fixed_string(buf.data() + i * size, size, pad));
    }
    return out;
  }

  // An attribute of exactly one value, or nullopt when absent.
  std::optional<Hid> open_attr(hid_t obj, const char* name, const std::string& obj_path) const {
    htri_t e = H5Aexists(obj, name);
    if (e < 0) fail(with_detail("cannot read " + attr_label(name, obj_path)));
    if (e == 0) return std::nullopt;
    Hid a(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
    if (!a) fail(with_detail("cannot read " + attr_label(name, obj_path)));
    Hid space(H5Aget_space(a.get()), H5Sclose);
    hssize_t n = space ? H5Sget_simple_extent_npoints(space.get()) : -1;
    if (n != 1) {
      fail(attr_label(name, obj_path) + " holds " + std::to_string(n) + " values, expected 1");
    }
    return a;
  }

  H5T_class_t attr_class(const Hid& a, const char* name, const std::string& obj_path) const {
    Hid type(H5Aget_type(a.get()), H5Tclose);
    if (!type) fail(with_detail("cannot read " + attr_label(name, obj_path)));
    return H5Tget_class(type.get());
  }

  std::optional<std::string> text_attr(hid_t obj, const char* name,
                                       const std::string& obj_path) const {
    std::optional<Hid> a = open_attr(obj, name, obj_path);
    if (!a) return std::nullopt;
    const std::string label = attr_label(name, obj_path);
    Hid ftype(H5Aget_type(a->get()), H5Tclose);
    if (!ftype) fail(with_detail("cannot read " + label));
    if (H5Tget_class(ftype.get()) != H5T_STRING) fail(label + " is not a string");
    const htri_t vlen = H5Tis_variable_str(ftype.get());
    const H5T_cset_t cset = H5Tget_cset(ftype.get());
    if (vlen < 0 || cset < 0) fail(with_detail("cannot read " + label));
    if (vlen) {
      Hid mtype = vlen_string_type(cset);
      char* p = nullptr;
      if (H5Aread(a->get(), mtype.get(), &p) < 0) fail(with_detail("cannot read " + label));
      std::string s = p ? p : "";
      H5free_memory(p);
      return s;
    }
    const size_t size = H5Tget_size(ftype.get());
    if (size == 0) fail("cannot read " + label);
    Hid mtype(H5Tcopy(ftype.get()), H5Tclose);
    std::vector<char> buf(size);
    if (H5Aread(a->get(), mtype.get(), buf.data()) < 0) fail(with_detail("cannot read " + label));
    return fixed_string(buf.data(), size, H5Tget_strpad(ftype.get()));
  }

  std::optional<int64_t> int_attr(hid_t obj, const char* name, const std::string& obj_path) const {
    std::optional<Hid> a = open_attr(obj, name, obj_path);
    if (!a) return std::nullopt;
    if (attr_class(*a, name, obj_path) != H5T_INTEGER) {
      fail(attr_label(name, obj_path) + " is not an integer");
    }
    int64_t v = 0;
    if (H5Aread(a->get(), H5T_NATIVE_INT64, &v) < 0) {
      fail(with_detail("cannot read " + attr_label(name, obj_path)));
    }
    return v;
  }

  std::optional<double> number_attr(hid_t obj, const char* name,
                                    const std::string& obj_path) const {
    std::optional<Hid> a = open_attr(obj, name, obj_path);
    if (!a) return std::nullopt;
    H5T_class_t c = attr_class(*a, name, obj_path);
    if (c != H5T_FLOAT && c != H5T_INTEGER) fail(attr_label(name, obj_path) + " is not a number");
    double v = 0;
    if (H5Aread(a->get(), H5T_NATIVE_DOUBLE, &v) < 0) {
      fail(with_detail("cannot read " + attr_label(name, obj_path)));
    }
    return v;
  }

  double required_number(hid_t obj, const char* name, const std::string& obj_path) const {
    std::optional<double> v = number_attr(obj, name, obj_path);
    if (!v) fail(attr_label(name, obj_path) + " is missing");
    return *v;
  }

  // Names of a group's members: creation order when the writer tracked it
  // (this one does), otherwise alphabetical.
  std::vector<std::string> member_names(hid_t group, const std::string& path) const {
    H5G_info_t info;
    if (H5Gget_info(group, &info) < 0) fail(with_detail("cannot read " + path));
    for (H5_index_t index : {H5_INDEX_CRT_ORDER, H5_INDEX_NAME}) {
      std::vector<std::string> names;
      bool ok = true;
      for (hsize_t i = 0; ok && i < info.nlinks; ++i) {
        ssize_t len =
            H5Lget_name_by_idx(group, ".", index, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT);
        if (len < 0) {
          ok = false;
          break;
        }
        std::string name(size_t(len) + 1, '\0');
        if (H5Lget_name_by_idx(group, ".", index, H5_ITER_INC, i, name.data(), name.size(),
                               H5P_DEFAULT) < 0) {
          ok = false;
          break;
        }
        name.resize(size_t(len));
        names.push_back(std::move(name));
      }
      if (ok) return names;
    }
    fail(with_detail("cannot list the members of " + path));
  }

  // Members of `group` that are groups, sorted by their `order` attribute
  // (members without one come last, in listing order).
  std::vector<std::pair<std::string, Hid>> ordered_groups(hid_t group,
                                                          const std::string& path) const {
    struct Entry {
      int64_t order;
      std::string name;
      Hid id;
    };
    std::vector<Entry> entries;
    for (std::string& name : member_names(group, path)) {
      Hid g = open_group(group, name, path + "/" + name);
      int64_t order = int_attr(g.get(), "order", path + "/" + name)
                          .value_or(std::numeric_limits<int64_t>::max());
      entries.push_back({order, std::move(name), std::move(g)});
    }
    std::stable_sort(entries.begin(), entries.end(),
                     [](const Entry& a, const Entry& b) { return a.order < b.order; });
    std::vector<std::pair<std::string, Hid>> out;
    for (Entry& e : entries) out.emplace_back(std::move(e.name), std::move(e.id));
    return out;
  }

  void read_dataset(RunFile& run) const {
    PlaceDataset& d = run.dataset;
    Hid g = open_group(id_.get(), "dataset", "/dataset");
    const hid_t gid = g.get();
    const std::string gp = "/dataset";
    d.name = text_attr(gid, "name", gp).value_or("");
    d.split = text_attr(gid, "split", gp).value_or("");
    d.db_root = text_attr(gid, "db_root", gp).value_or("");
    d.q_root = text_attr(gid, "q_root", gp).value_or("");
    run.radius_m = required_number(gid, "radius_m", gp);
    d.pos_dist_thr = required_number(gid, "pos_dist_thr", gp);
    d.non_triv_pos_dist_sq_thr = required_number(gid, "non_triv_pos_dist_sq_thr", gp);
    d.pos_dist_sq_thr =
        number_attr(gid, "pos_dist_sq_thr", gp).value_or(d.pos_dist_thr * d.pos_dist_thr);

    Array db_image = open_array(gid, gp, "db_image", H5T_STRING);
    expect_shape(db_image, {-1}, "Ndb (one name per database image)");
    const int64_t ndb = int64_t(db_image.dim(0));
    Array db_utm = open_array(gid, gp, "db_utm", H5T_FLOAT);
    expect_shape(db_utm, {ndb, 2}, std::to_string(ndb) + "x2 (as many rows as db_image)");
    Array q_image = open_array(gid, gp, "q_image", H5T_STRING);
    expect_shape(q_image, {-1}, "Nq (one name per query image)");
    const int64_t nq = int64_t(q_image.dim(0));
    Array q_utm = open_array(gid, gp, "q_utm", H5T_FLOAT);
    expect_shape(q_utm, {nq, 2}, std::to_string(nq) + "x2 (as many rows as q_image)");
    d.db_images = read_strings(db_image);
    d.utm_db = read_f64(db_utm);
    d.q_images = read_strings(q_image);
    d.utm_q = read_f64(q_utm);

    const std::string pp = gp + "/positives";
    Hid p = open_group(gid, "positives", pp);
    Array offsets = open_array(p.get(), pp, "offsets", H5T_INTEGER);
    expect_shape(offsets, {nq + 1}, std::to_string(nq + 1) + " (Nq + 1)");
    Array indices = open_array(p.get(), pp, "indices", H5T_INTEGER);
    expect_shape(indices, {-1}, "N (1-D)");
    run.positives.offsets = read_i64_vector(offsets);
    run.positives.indices = read_i64_vector(indices);
  }

  void read_methods(RunFile& run) const {
    const int64_t ndb = int64_t(run.dataset.db_images.size());
    const int64_t nq = int64_t(run.dataset.q_images.size());
    const std::string nq_s = std::to_string(nq), ndb_s = std::to_string(ndb);
    Hid methods = open_group(id_.get(), "methods", "/methods");
    for (auto& [name, g] : ordered_groups(methods.get(), "/methods")) {
      MethodRecord m;
      m.name = name;
      const std::string mp = "/methods/" + name;
      const hid_t gid = g.get();
      m.kind = text_attr(gid, "kind", mp).value_or("external");
      m.backbone = text_attr(gid, "backbone", mp).value_or("");
      m.loss = text_attr(gid, "loss", mp).value_or("");
      m.checkpoint = text_attr(gid, "checkpoint", mp).value_or("");
      m.notes = text_attr(gid, "notes", mp).value_or("");
      m.warning = text_attr(gid, "warning", mp).value_or("");
      m.input_size = int_attr(gid, "input_size", mp).value_or(0);

      Array db_mu = open_array(gid, mp, "db_mu", H5T_FLOAT);
      expect_shape(db_mu, {ndb, -1}, ndb_s + "xD");
      m.dim = int64_t(db_mu.dim(1));
      if (m.dim < 1) {
        fail(db_mu.path + " has shape " + shape_text(db_mu.dims) + ", expected " + ndb_s +
             "xD with D >= 1");
      }
      const std::string d_s = std::to_string(m.dim);
      Array q_mu = open_array(gid, mp, "q_mu", H5T_FLOAT);
      expect_shape(q_mu, {nq, m.dim}, nq_s + "x" + d_s + " (D of db_mu)");

      const bool has_db_sigma = has_link(gid, "db_sigma_sq", mp + "/db_sigma_sq");
      const bool has_q_sigma = has_link(gid, "q_sigma_sq", mp + "/q_sigma_sq");
      if (has_db_sigma != has_q_sigma) {
        fail(mp + (has_db_sigma ? "/q_sigma_sq is missing (db_sigma_sq is present)"
                                : "/db_sigma_sq is missing (q_sigma_sq is present)"));
      }
      std::optional<Array> db_sigma, q_sigma;
      if (has_db_sigma) {
        db_sigma = open_array(gid, mp, "db_sigma_sq", H5T_FLOAT);
        expect_shape(*db_sigma, {ndb, -1}, ndb_s + "xDs");
        m.sigma_dim = int64_t(db_sigma->dim(1));
        if (m.sigma_dim < 1) {
          fail(db_sigma->path + " has shape " + shape_text(db_sigma->dims) + ", expected " + ndb_s +
               "xDs with Ds >= 1 (leave it out when Ds = 0)");
        }
        q_sigma = open_array(gid, mp, "q_sigma_sq", H5T_FLOAT);
        expect_shape(*q_sigma, {nq, m.sigma_dim},
                     nq_s + "x" + std::to_string(m.sigma_dim) + " (Ds of db_sigma_sq)");
      }

      Array preds = open_array(gid, mp, "preds", H5T_INTEGER);
      expect_shape(preds, {nq, -1}, nq_s + "xK");
      const int64_t k = int64_t(preds.dim(1));
      Array dists = open_array(gid, mp, "dists", H5T_FLOAT);
      expect_shape(dists, {nq, k}, nq_s + "x" + std::to_string(k) + " (the shape of preds)");

      if (opt_.load_descriptors) {
        m.db_mu = read_f32(db_mu);
        m.q_mu = read_f32(q_mu);
        if (db_sigma) {
          m.db_sigma_sq = read_f32(*db_sigma);
          m.q_sigma_sq = read_f32(*q_sigma);
        } else {
          m.db_sigma_sq = MatrixF(ndb, 0);
          m.q_sigma_sq = MatrixF(nq, 0);
        }
      }
      m.retrieval.preds = read_i64(preds);
      m.retrieval.dists = read_f32(dists);
      run.methods.push_back(std::move(m));
    }
  }

  void read_training(RunFile& run) const {
    if (!has_link(id_.get(), "training", "/training")) return;
    Hid training = open_group(id_.get(), "training", "/training");
    for (auto& [name, g] : ordered_groups(training.get(), "/training")) {
      TrainingCurves t;
      t.name = name;
      const std::string tp = "/training/" + name;
      for (const std::string& series : member_names(g.get(), tp)) {
        Array a = open_array(g.get(), tp, series, H5T_FLOAT);
        expect_shape(a, {-1}, "N (one value per epoch)");
        t.series.emplace_back(series, read_f64_vector(a));
      }
      run.training.push_back(std::move(t));
    }
  }

  std::string file_;
  RunReadOptions opt_;
  Hid id_;
};

}  // namespace

const MethodRecord* RunFile::find_method(const std::string& name) const {
  for (const MethodRecord& m : methods) {
    if (m.name == name) return &m;
  }
  return nullptr;
}

void validate_run(const RunFile& run, const std::string& what) {
  check_dataset(run, what);
  const int64_t ndb = run.dataset.num_db();
  const int64_t nq = run.dataset.num_queries();
  check_positives(run.positives, nq, ndb, what);
  std::set<std::string> names;
  for (const MethodRecord& m : run.methods) {
    if (!valid_link_name(m.name)) {
      throw StunError(what + ": method name '" + m.name + "' is empty, '.' or contains '/'");
    }
    if (!names.insert(m.name).second) {
      throw StunError(what + ": method '" + m.name + "' appears twice");
    }
    check_method(m, nq, ndb, what);
  }
  names.clear();
  for (const TrainingCurves& t : run.training) {
    if (!valid_link_name(t.name)) {
      throw StunError(what + ": training name '" + t.name + "' is empty, '.' or contains '/'");
    }
    if (!names.insert(t.name).second) {
      throw StunError(what + ": training curves '" + t.name + "' appear twice");
    }
    check_training(t, what);
  }
}

void write_run_file(const fs::path& path, const RunFile& run) {
  const std::string what = path.string();
  validate_run(run, what);
  check_all_text(run, what);
  for (const MethodRecord& m : run.methods) {
    if (descriptors_absent(m)) {
      throw StunError(what + ": " + method_path(m) +
                      " has no descriptors loaded (read with load_descriptors = false), so it "
                      "cannot be written");
    }
  }
  QuietHdf5 quiet;
  write_atomically(path, [&](const fs::path& tmp) {
    RunWriter writer(path, tmp);
    writer.write(run);
  });
}

RunFile read_run_file(const fs::path& path, const RunReadOptions& opt) {
  QuietHdf5 quiet;
  try {
    RunReader reader(path, opt);
    return reader.read();
  } catch (const std::bad_alloc&) {
    throw StunError(path.string() + ": damaged (an array is too large to load)");
  } catch (const std::length_error&) {
    throw StunError(path.string() + ": damaged (an array is too large to load)");
  }
}

bool is_run_file(const fs::path& path) {
  try {
    QuietHdf5 quiet;
    RunReader reader(path, {});
    reader.check_format();
    return true;
  } catch (...) {
    return false;
  }
}

}  // namespace stun
