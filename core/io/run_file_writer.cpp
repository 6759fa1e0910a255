#include <cmath>
#include <system_error>

#include "core/io/run_file_internal.h"
#include "core/util/error.h"

#ifndef STUN_VERSION
#define STUN_VERSION "0.1.0"
#endif

namespace stun::run_file {
namespace fs = std::filesystem;
using namespace hdf5;
namespace {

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
    strings(gid, "db_image", "/dataset/db_image", d.db_images);
    matrix(gid, "db_utm", "/dataset/db_utm", d.utm_db, 2);
    strings(gid, "q_image", "/dataset/q_image", d.q_images);
    matrix(gid, "q_utm", "/dataset/q_utm", d.utm_q, 2);
    Hid p = group(gid, "positives", "/dataset/positives");
    vector_i64(p.get(), "offsets", "/dataset/positives/offsets", run.positives.offsets);
    vector_i64(p.get(), "indices", "/dataset/positives/indices", run.positives.indices);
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
        strings(g.get(), a.name, path + "/" + a.name, a.labels);
      } else {
        vector_f64(g.get(), a.name, path + "/" + a.name, a.numbers);
      }
    }
  }

  void write_methods(const RunFile& run) {
    Hid methods = group(file_.get(), "methods", "/methods");
    int64_t order = 0;
    for (const MethodRecord& m : run.methods) {
      if (m.is_derived()) continue;  // recomputed on opening, never stored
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
      attr_int(gid, "order", order++, mp);
      matrix(gid, "db_mu", mp + "/db_mu", m.db_mu);
      matrix(gid, "q_mu", mp + "/q_mu", m.q_mu);
      if (m.db_sigma_sq.cols > 0) matrix(gid, "db_sigma_sq", mp + "/db_sigma_sq", m.db_sigma_sq);
      if (m.q_sigma_sq.cols > 0) matrix(gid, "q_sigma_sq", mp + "/q_sigma_sq", m.q_sigma_sq);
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

}  // namespace

void write_run(const fs::path& target, const fs::path& tmp, const RunFile& run) {
  RunWriter writer(target, tmp);
  writer.write(run);
}

}  // namespace stun::run_file
