// The run file's writer: RunFileStream, through which write_run_file() also
// writes. Arrays are contiguous and uncompressed, so h5py and MATLAB read
// them straight, and are filled by row blocks (hyperslabs).

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdint>
#include <set>
#include <system_error>

#include "core/io/run_file_internal.h"
#include "core/io/run_file_stream.h"
#include "core/util/atomic_file.h"
#include "core/util/clock.h"
#include "core/util/error.h"

#ifndef STUN_VERSION
#define STUN_VERSION "0.1.0"
#endif

namespace stun {
namespace fs = std::filesystem;
using namespace run_file;
using namespace hdf5;
namespace {

// One array of the file, created at its full shape and filled by rows.
struct Array {
  Hid ds;
  std::string path;
  hsize_t rows = 0, cols = 0;  // cols 1 for a vector
  hsize_t written = 0;         // rows written so far
};

class RunWriter {
 public:
  // `target` names the file in messages; the data go to `tmp`.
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

  void need(bool ok, const std::string& where) const {
    if (!ok) throw StunError(with_detail(target_ + ": cannot write " + where));
  }

  // The root's attributes but "format", /dataset and /methods.
  void write_header(const RunFile& run) {
    const hid_t root = file_.get();
    attr_int(root, "version", kVersion, "/");
    attr_text(root, "created", run.created.empty() ? utc_now_iso8601() : run.created, "/");
    attr_text(root, "tool",
              run.tool.empty() ? std::string("stun-studio ") + STUN_VERSION : run.tool, "/");
    write_dataset(run);
    methods_ = group(file_.get(), "methods", "/methods");
    // On disk now, so a writer killed later leaves a temporary that reads
    // as an unfinished run (check_run_format), not as damage.
    need(H5Fflush(file_.get(), H5F_SCOPE_GLOBAL) >= 0, "file");
  }

  // /methods/NAME, its attributes, and its arrays created at full size in
  // the order db_mu, q_mu, db_sigma_sq, q_sigma_sq, preds, dists.
  std::vector<Array> begin_method(const MethodRecord& m, int64_t order, hsize_t nq, hsize_t ndb,
                                  hsize_t k, bool db_variances) {
    const std::string mp = method_path(m);
    Hid g = group(methods_.get(), m.name, mp);
    const hid_t gid = g.get();
    attr_text(gid, "kind", m.kind, mp);
    attr_text(gid, "backbone", m.backbone, mp);
    attr_text(gid, "loss", m.loss, mp);
    attr_text(gid, "checkpoint", m.checkpoint, mp);
    attr_int(gid, "input_size", m.input_size, mp);
    attr_text(gid, "notes", m.notes, mp);
    if (!m.warning.empty()) attr_text(gid, "warning", m.warning, mp);
    attr_int(gid, "order", order, mp);
    const hsize_t d = hsize_t(m.dim), ds = hsize_t(m.sigma_dim);
    std::vector<Array> a;
    a.push_back(create(gid, "db_mu", mp, H5T_IEEE_F32LE, {ndb, d}));
    a.push_back(create(gid, "q_mu", mp, H5T_IEEE_F32LE, {nq, d}));
    // An array the method does not store keeps its name for messages.
    auto absent = [&](const char* name) {
      Array none;
      none.path = mp + "/" + name;
      return none;
    };
    if (ds > 0 && db_variances)
      a.push_back(create(gid, "db_sigma_sq", mp, H5T_IEEE_F32LE, {ndb, ds}));
    else
      a.push_back(absent("db_sigma_sq"));
    if (ds > 0)
      a.push_back(create(gid, "q_sigma_sq", mp, H5T_IEEE_F32LE, {nq, ds}));
    else
      a.push_back(absent("q_sigma_sq"));
    a.push_back(create(gid, "preds", mp, H5T_STD_I64LE, {nq, k}));
    a.push_back(create(gid, "dists", mp, H5T_IEEE_F32LE, {nq, k}));
    return a;
  }

  // `rows` rows of `a` from its next unwritten row.
  void write_rows(Array& a, hid_t mem_type, hsize_t rows, const void* data) {
    STUN_CHECK_LE(a.written + rows, a.rows, "RunWriter: rows past the end of " + a.path);
    if (rows > 0 && a.cols > 0) {
      Hid file_space(H5Dget_space(a.ds.get()), H5Sclose);
      need(bool(file_space), a.path);
      const int rank = H5Sget_simple_extent_ndims(file_space.get());
      const hsize_t start[2] = {a.written, 0}, count[2] = {rows, a.cols};
      need(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start, nullptr, count, nullptr) >=
               0,
           a.path);
      Hid mem_space(H5Screate_simple(rank, count, nullptr), H5Sclose);
      need(bool(mem_space), a.path);
      need(
          H5Dwrite(a.ds.get(), mem_type, mem_space.get(), file_space.get(), H5P_DEFAULT, data) >= 0,
          a.path);
    }
    a.written += rows;
  }

  void write_verification(const std::vector<VerificationRecord>& list) {
    if (list.empty()) return;
    Hid root = group(file_.get(), "verification", "/verification");
    for (size_t i = 0; i < list.size(); ++i) {
      const VerificationRecord& v = list[i];
      const std::string vp = "/verification/" + v.method;
      Hid g = group(root.get(), v.method, vp);
      attr_int(g.get(), "order", int64_t(i), vp);
      attr_text(g.get(), "features", v.features, vp);
      attr_text(g.get(), "matching", v.matching, vp);
      attr_text(g.get(), "created", v.created.empty() ? utc_now_iso8601() : v.created, vp);
      std::vector<int32_t> counts(v.inliers.data.size());
      for (size_t j = 0; j < counts.size(); ++j)
        counts[j] = int32_t(std::min<int64_t>(v.inliers.data[j], INT32_MAX));
      array(g.get(), "inliers", vp, H5T_STD_I32LE, H5T_NATIVE_INT32,
            {hsize_t(v.inliers.rows), hsize_t(v.inliers.cols)}, counts.data());
    }
  }

  void write_training(const std::vector<TrainingCurves>& curves) {
    Hid training = group(file_.get(), "training", "/training");
    for (size_t i = 0; i < curves.size(); ++i) {
      const TrainingCurves& t = curves[i];
      const std::string tp = "/training/" + t.name;
      Hid g = group(training.get(), t.name, tp);
      attr_int(g.get(), "order", int64_t(i), tp);
      for (const auto& [name, values] : t.series) {
        vector_f64(g.get(), name, tp, values);
      }
    }
  }

  // The "format" attribute last: only a finished file says it is a run.
  void finish() {
    methods_.close();
    attr_text(file_.get(), "format", kFormat, "/");
    need(H5Fflush(file_.get(), H5F_SCOPE_GLOBAL) >= 0, "file");
    need(file_.close(), "file");
  }

 private:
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

  // A contiguous, uncompressed dataset of the given shape (1 or 2 axes).
  Array create(hid_t parent, const std::string& name, const std::string& parent_path,
               hid_t file_type, const std::vector<hsize_t>& dims) {
    Array a;
    a.path = parent_path + "/" + name;
    a.rows = dims[0];
    a.cols = dims.size() > 1 ? dims[1] : 1;
    Hid space(H5Screate_simple(int(dims.size()), dims.data(), nullptr), H5Sclose);
    Hid dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
    need(space && dcpl, a.path);
    need(H5Pset_layout(dcpl.get(), H5D_CONTIGUOUS) >= 0, a.path);
    // Every element is written, so skip the fill (not allowed for
    // variable-length strings).
    if (H5Tget_class(file_type) != H5T_STRING) {
      need(H5Pset_fill_time(dcpl.get(), H5D_FILL_TIME_NEVER) >= 0, a.path);
    }
    a.ds = Hid(H5Dcreate2(parent, name.c_str(), file_type, space.get(), lcpl_.get(), dcpl.get(),
                          H5P_DEFAULT),
               H5Dclose);
    need(bool(a.ds), a.path);
    return a;
  }

  // A whole array at once, closed after. `parent_path` names the parent
  // group in messages, as for the helpers below.
  void array(hid_t parent, const std::string& name, const std::string& parent_path, hid_t file_type,
             hid_t mem_type, const std::vector<hsize_t>& dims, const void* data) {
    Array a = create(parent, name, parent_path, file_type, dims);
    write_rows(a, mem_type, a.rows, data);
    need(a.ds.close(), a.path);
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
    // Roots are stored absolute, so the run opens from any working folder,
    // and relative to the run file's folder, so a run moved together with
    // its dataset still finds the images.
    const fs::path here = fs::absolute(fs::path(target_)).parent_path();
    for (const auto& [name, root] :
         {std::pair<const char*, const std::string*>{"db_root", &d.db_root},
          {"q_root", &d.q_root}}) {
      const fs::path abs = root->empty() ? fs::path() : fs::absolute(*root).lexically_normal();
      attr_text(gid, name, abs.string(), "/dataset");
      if (!abs.empty())
        attr_text(gid, (std::string(name) + "_from_run").c_str(),
                  abs.lexically_relative(here).string(), "/dataset");
    }
    attr_double(gid, "radius_m", run.radius_m, "/dataset");
    attr_double(gid, "pos_dist_thr", d.pos_dist_thr, "/dataset");
    attr_double(gid, "pos_dist_sq_thr", d.pos_dist_sq_thr, "/dataset");
    attr_double(gid, "non_triv_pos_dist_sq_thr", d.non_triv_pos_dist_sq_thr, "/dataset");
    strings(gid, "db_image", "/dataset", d.db_images);
    array(gid, "db_utm", "/dataset", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {hsize_t(d.utm_db.rows), 2},
          d.utm_db.data.data());
    strings(gid, "q_image", "/dataset", d.q_images);
    array(gid, "q_utm", "/dataset", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, {hsize_t(d.utm_q.rows), 2},
          d.utm_q.data.data());
    Hid p = group(gid, "positives", "/dataset/positives");
    vector_i64(p.get(), "offsets", "/dataset/positives", run.positives.offsets);
    vector_i64(p.get(), "indices", "/dataset/positives", run.positives.indices);
    attributes(gid, "q_attributes", d.q_attributes);
    attributes(gid, "db_attributes", d.db_attributes);
  }

  // One 1-D dataset per attribute: float64 numbers or UTF-8 strings. The
  // group is only written when there are attributes.
  void attributes(hid_t parent, const std::string& name, const std::vector<Attribute>& list) {
    if (list.empty()) return;
    const std::string path = "/dataset/" + name;
    Hid g = group(parent, name, path);
    for (const Attribute& a : list) {
      if (a.is_text()) {
        strings(g.get(), a.name, path, a.labels);
      } else {
        vector_f64(g.get(), a.name, path, a.numbers);
      }
    }
  }

  std::string target_;
  Hid file_, lcpl_, text_, methods_;
};

// A method being streamed: its record without arrays (for the final
// check), its arrays, and whether its retrieval was written.
struct StreamedMethod {
  MethodRecord shapes;
  std::vector<Array> arrays;  // db_mu, q_mu, db_sigma_sq, q_sigma_sq, preds, dists
  bool retrieval = false;
};

}  // namespace

struct RunFileStream::Impl {
  QuietHdf5 quiet;
  PendingFile file;  // declared before the writer: the file closes before the temporary goes
  RunWriter writer;
  Values values;
  int64_t nq, ndb;
  std::vector<StreamedMethod> methods;
  std::vector<VerificationRecord> verification;
  std::set<std::string> names;
  bool committed = false;

  Impl(const fs::path& path, const RunFile& run, Values v)
      : file(path),
        writer(path, file.temporary()),
        values(v),
        nq(run.dataset.num_queries()),
        ndb(run.dataset.num_db()) {}

  std::string what() const { return file.target().string(); }

  StreamedMethod& method(int i) {
    STUN_CHECK(!committed, "RunFileStream: used after commit()");
    STUN_CHECK_GE(i, 0, "RunFileStream: no such method");
    STUN_CHECK_LT(size_t(i), methods.size(), "RunFileStream: no such method");
    return methods[size_t(i)];
  }

  // A block for the next rows of `a`: its shape and (unless kChecked) its
  // values. Every block of a call is checked before any is written.
  void check(const Array& a, const MatrixF& m, int64_t expect_rows, bool variance) const {
    if (!a.ds) {
      if (m.cols != 0)  // Ndb x 0 or Nq x 0 (as read for Ds = 0) is nothing to store
        throw StunError(what() + ": " + a.path + " gets a block of shape " + m.shape() +
                        ", but is not stored by this method (Ds = 0, or no database variances)");
      return;
    }
    if (m.cols != int64_t(a.cols) || (expect_rows >= 0 && m.rows != expect_rows) ||
        a.written + hsize_t(m.rows) > a.rows) {
      throw StunError(what() + ": " + a.path + " gets a block of shape " + m.shape() + " after " +
                      std::to_string(a.written) + " of its " + std::to_string(a.rows) +
                      " rows of " + std::to_string(a.cols) + " columns");
    }
    if (values == Values::kCheck) check_rows(m, int64_t(a.written), variance, what(), a.path);
  }
  void put(Array& a, const MatrixF& m) {
    if (a.ds) writer.write_rows(a, H5T_NATIVE_FLOAT, hsize_t(m.rows), m.data.data());
  }
  // The next rows of descriptors `mu` and their variances (when `var` is
  // stored), both checked before either is written.
  void write_block(Array& mu_array, Array& var, const MatrixF& mu, const MatrixF& sigma_sq) {
    if (var.ds && sigma_sq.rows != mu.rows) {
      throw StunError(what() + ": " + var.path + " gets " + std::to_string(sigma_sq.rows) +
                      " rows beside " + std::to_string(mu.rows) + " rows of descriptors");
    }
    check(mu_array, mu, -1, false);
    check(var, sigma_sq, -1, true);
    put(mu_array, mu);
    put(var, sigma_sq);
  }
};

RunFileStream::RunFileStream(const fs::path& path, const RunFile& run, Values values) {
  const std::string what = path.string();
  if (values == Values::kCheck) {
    check_dataset(run, what);
    check_positives(run.positives, run.dataset.num_queries(), run.dataset.num_db(), what);
    check_all_text(run, what);
  }
  // A killed earlier write of this folder's runs left its temporaries.
  remove_stale_temporaries(path.has_parent_path() ? path.parent_path() : fs::path("."));
  impl_ = std::make_unique<Impl>(path, run, values);
  impl_->writer.write_header(run);
}

RunFileStream::~RunFileStream() = default;

const fs::path& RunFileStream::path() const { return impl_->file.target(); }

int RunFileStream::add_method(const MethodRecord& m, int64_t k, bool db_variances) {
  Impl& s = *impl_;
  STUN_CHECK(!s.committed, "RunFileStream: used after commit()");
  const std::string what = s.what();
  if (!valid_link_name(m.name))
    throw StunError(what + ": method name '" + m.name + "' is empty, '.' or contains '/'");
  if (s.names.count(m.name)) throw StunError(what + ": method '" + m.name + "' appears twice");
  if (m.is_derived())
    throw StunError(what + ": derived method '" + m.name + "' is computed on opening, not stored");
  if (std::find(std::begin(kKinds), std::end(kKinds), m.kind) == std::end(kKinds))
    throw StunError(what + ": " + method_path(m) + ": kind '" + m.kind +
                    "' is not one of stun, teacher, mc_dropout, pfe, pfe_mls, btl, external");
  if (m.dim < 1) throw StunError(what + ": " + method_path(m) + " has no dimensions (D < 1)");
  if (m.sigma_dim < 0) throw StunError(what + ": " + method_path(m) + ": sigma_dim is negative");
  if (k < 1 || k > s.ndb)
    throw StunError(what + ": " + method_path(m) + ": retrieval depth " + std::to_string(k) +
                    " is outside 1.." + std::to_string(s.ndb));
  StreamedMethod sm;
  sm.shapes = without_arrays(m);
  RunFile texts;
  texts.methods.push_back(sm.shapes);
  check_all_text(texts, what);
  s.names.insert(m.name);
  sm.arrays = s.writer.begin_method(m, int64_t(s.methods.size()), hsize_t(s.nq), hsize_t(s.ndb),
                                    hsize_t(k), db_variances);
  s.methods.push_back(std::move(sm));
  return int(s.methods.size()) - 1;
}

void RunFileStream::write_queries(int method, const MatrixF& mu, const MatrixF& sigma_sq) {
  StreamedMethod& m = impl_->method(method);
  impl_->write_block(m.arrays[1], m.arrays[3], mu, sigma_sq);
}

void RunFileStream::write_database(int method, const MatrixF& mu, const MatrixF& sigma_sq) {
  StreamedMethod& m = impl_->method(method);
  impl_->write_block(m.arrays[0], m.arrays[2], mu, sigma_sq);
}

int64_t RunFileStream::database_rows_written(int method) const {
  return int64_t(impl_->method(method).arrays[0].written);
}

void RunFileStream::write_retrieval(int method, const Retrieval& r) {
  Impl& s = *impl_;
  StreamedMethod& m = s.method(method);
  if (m.retrieval) throw StunError(s.what() + ": " + method_path(m.shapes) + ": retrieval twice");
  if (r.preds.rows != s.nq || r.preds.cols != int64_t(m.arrays[4].cols)) {
    throw StunError(s.what() + ": " + m.arrays[4].path + " has shape " + std::to_string(s.nq) +
                    "x" + std::to_string(m.arrays[4].cols) + " but the retrieval is " +
                    r.preds.shape());
  }
  m.shapes.retrieval = r;
  // The method's checks as the reader makes them (kind, input size, ranges).
  check_method(m.shapes, s.nq, s.ndb, s.what());
  s.writer.write_rows(m.arrays[4], H5T_NATIVE_INT64, hsize_t(s.nq), r.preds.data.data());
  s.writer.write_rows(m.arrays[5], H5T_NATIVE_FLOAT, hsize_t(s.nq), r.dists.data.data());
  m.shapes.retrieval = Retrieval();
  m.retrieval = true;
}

void RunFileStream::write_verification(const VerificationRecord& v) {
  Impl& s = *impl_;
  STUN_CHECK(!s.committed, "RunFileStream: used after commit()");
  const StreamedMethod* m = nullptr;
  for (const StreamedMethod& sm : s.methods)
    if (sm.shapes.name == v.method) m = &sm;
  for (const VerificationRecord& o : s.verification)
    if (o.method == v.method)
      throw StunError(s.what() + ": /verification/" + v.method + " appears twice");
  check_verification(v, m ? &m->shapes : nullptr, m ? int64_t(m->arrays[4].cols) : 0, s.nq,
                     s.what());
  s.verification.push_back(v);
}

void RunFileStream::commit(const std::vector<TrainingCurves>& training) {
  Impl& s = *impl_;
  STUN_CHECK(!s.committed, "RunFileStream: committed twice");
  const std::string what = s.what();
  for (StreamedMethod& m : s.methods) {
    if (!m.retrieval)
      throw StunError(what + ": " + method_path(m.shapes) + " has no retrieval written");
    for (Array& a : m.arrays) {
      if (a.ds && a.written != a.rows)
        throw StunError(what + ": " + a.path + " has " + std::to_string(a.written) + " of its " +
                        std::to_string(a.rows) + " rows written");
    }
  }
  std::set<std::string> names;
  for (const TrainingCurves& t : training) {
    if (!valid_link_name(t.name))
      throw StunError(what + ": training name '" + t.name + "' is empty, '.' or contains '/'");
    if (!names.insert(t.name).second)
      throw StunError(what + ": training curves '" + t.name + "' appear twice");
    check_training(t, what);
  }
  RunFile texts;
  texts.training = training;
  check_all_text(texts, what);
  for (StreamedMethod& m : s.methods)
    for (Array& a : m.arrays)
      if (a.ds) s.writer.need(a.ds.close(), a.path);
  s.writer.write_verification(s.verification);
  s.writer.write_training(training);
  s.writer.finish();
  s.file.commit();
  s.committed = true;
}

}  // namespace stun
