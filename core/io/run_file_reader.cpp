#include <algorithm>
#include <cmath>
#include <limits>
#include <new>
#include <optional>
#include <set>
#include <system_error>

#include "core/io/run_file_internal.h"
#include "core/util/error.h"

namespace stun::run_file {
namespace fs = std::filesystem;
using namespace hdf5;
namespace {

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
    if (has == 0) {
      // RunFileStream writes "format" last: a file with the rest of the
      // root's attributes is a run whose writer stopped (killed) before it
      // was finished.
      if (H5Aexists(root, "version") > 0 && H5Aexists(root, "tool") > 0)
        fail(
            "an unfinished run file: its writer stopped before the end (attribute 'format', "
            "written last, is missing)");
      fail("not a STUN run file (attribute 'format' is missing)");
    }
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
    refuse_outside_references(id_.get(), file_);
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

  // An image root as stored; when that folder is not there, the same root
  // relative to the run file's folder (a run moved with its dataset, or a
  // root written relative by an older version).
  std::string image_root(hid_t gid, const char* name, const std::string& gp) const {
    const std::string stored = text_attr(gid, name, gp).value_or("");
    std::error_code ec;
    if (stored.empty() || fs::is_directory(stored, ec)) return stored;
    const fs::path here = fs::absolute(fs::path(file_)).parent_path();
    const std::string relative =
        text_attr(gid, (std::string(name) + "_from_run").c_str(), gp).value_or("");
    if (!relative.empty() && fs::is_directory(here / relative, ec))
      return (here / relative).lexically_normal().string();
    if (fs::path(stored).is_relative() && fs::is_directory(here / stored, ec))
      return (here / stored).lexically_normal().string();
    return stored;
  }

  void read_dataset(RunFile& run) const {
    PlaceDataset& d = run.dataset;
    Hid g = open_group(id_.get(), "dataset", "/dataset");
    const hid_t gid = g.get();
    const std::string gp = "/dataset";
    d.name = text_attr(gid, "name", gp).value_or("");
    d.split = text_attr(gid, "split", gp).value_or("");
    d.db_root = image_root(gid, "db_root", gp);
    d.q_root = image_root(gid, "q_root", gp);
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
    d.q_attributes = read_attributes(gid, gp, "q_attributes", nq);
    d.db_attributes = read_attributes(gid, gp, "db_attributes", ndb);
  }

  // Optional (runs written before 0.2 have none): one 1-D float or string
  // dataset per attribute, with one value per image.
  std::vector<Attribute> read_attributes(hid_t parent, const std::string& parent_path,
                                         const std::string& name, int64_t count) const {
    std::vector<Attribute> out;
    const std::string path = parent_path + "/" + name;
    if (!has_link(parent, name, path)) return out;
    Hid g = open_group(parent, name, path);
    const std::string per = std::to_string(count) + " (one value per " +
                            (name == "q_attributes" ? "query" : "database image") + ")";
    for (const std::string& member : member_names(g.get(), path)) {
      Attribute a;
      a.name = member;
      Hid obj = open(g.get(), member, path + "/" + member, H5I_DATASET);
      Hid type(H5Dget_type(obj.get()), H5Tclose);
      if (!type) fail(with_detail("cannot read the type of " + path + "/" + member));
      const H5T_class_t cls = H5Tget_class(type.get());
      if (cls == H5T_STRING) {
        a.kind = Attribute::Kind::Text;
        Array arr = open_array(g.get(), path, member, H5T_STRING);
        expect_shape(arr, {count}, per);
        a.labels = read_strings(arr);
      } else if (cls == H5T_FLOAT || cls == H5T_INTEGER) {
        Array arr = open_array(g.get(), path, member, cls);
        expect_shape(arr, {count}, per);
        a.numbers = read_f64_vector(arr);
      } else {
        fail(path + "/" + member + " has type " + class_text(cls) + ", expected float or string");
      }
      out.push_back(std::move(a));
    }
    return out;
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
      // Query-only variances are allowed (most evaluations have nothing else);
      // database-only ones are not: the per-query uncertainty needs the queries'.
      if (has_db_sigma && !has_q_sigma) {
        fail(mp +
             "/q_sigma_sq is missing (db_sigma_sq is present; the per-query uncertainty "
             "needs the query variances)");
      }
      std::optional<Array> db_sigma, q_sigma;
      if (has_q_sigma) {
        q_sigma = open_array(gid, mp, "q_sigma_sq", H5T_FLOAT);
        expect_shape(*q_sigma, {nq, -1}, nq_s + "xDs");
        m.sigma_dim = int64_t(q_sigma->dim(1));
        if (m.sigma_dim < 1) {
          fail(q_sigma->path + " has shape " + shape_text(q_sigma->dims) + ", expected " + nq_s +
               "xDs with Ds >= 1 (leave it out when Ds = 0)");
        }
      }
      if (has_db_sigma) {
        db_sigma = open_array(gid, mp, "db_sigma_sq", H5T_FLOAT);
        expect_shape(*db_sigma, {ndb, m.sigma_dim},
                     ndb_s + "x" + std::to_string(m.sigma_dim) + " (Ds of q_sigma_sq)");
      }

      Array preds = open_array(gid, mp, "preds", H5T_INTEGER);
      expect_shape(preds, {nq, -1}, nq_s + "xK");
      const int64_t k = int64_t(preds.dim(1));
      Array dists = open_array(gid, mp, "dists", H5T_FLOAT);
      expect_shape(dists, {nq, k}, nq_s + "x" + std::to_string(k) + " (the shape of preds)");

      const bool all = opt_.load_descriptors ||
                       std::find(opt_.descriptor_kinds.begin(), opt_.descriptor_kinds.end(),
                                 m.kind) != opt_.descriptor_kinds.end();
      if (all) {
        m.db_mu = read_f32(db_mu);
        m.q_mu = read_f32(q_mu);
        m.q_sigma_sq = q_sigma ? read_f32(*q_sigma) : MatrixF(nq, 0);
        m.db_sigma_sq = db_sigma ? read_f32(*db_sigma) : MatrixF(ndb, 0);
      } else if (opt_.load_query_variances && q_sigma) {
        m.q_sigma_sq = read_f32(*q_sigma);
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

RunFile read_run(const fs::path& path, const RunReadOptions& opt) {
  RunReader reader(path, opt);
  return reader.read();
}

void check_run_format(const fs::path& path) {
  RunReader reader(path, {});
  reader.check_format();
}

}  // namespace stun::run_file
