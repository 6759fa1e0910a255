// The run file reader's groups (run_file_reader_internal.h): /dataset with
// its images, positives and attributes, /methods (descriptors, variances and
// retrieval, as far as the read options ask) and /training.

#include <algorithm>
#include <optional>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "core/io/run_file_reader_internal.h"

namespace stun::run_file {
namespace fs = std::filesystem;
using namespace hdf5;

std::string RunReader::image_root(hid_t gid, const char* name, const std::string& gp) const {
  std::string stored = text_attr(gid, name, gp).value_or("");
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

void RunReader::read_dataset(RunFile& run) const {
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

std::vector<Attribute> RunReader::read_attributes(hid_t parent, const std::string& parent_path,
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

void RunReader::read_methods(RunFile& run) const {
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

void RunReader::read_verification(RunFile& run) const {
  if (!has_link(id_.get(), "verification", "/verification")) return;
  const int64_t nq = int64_t(run.dataset.q_images.size());
  Hid root = open_group(id_.get(), "verification", "/verification");
  for (auto& [name, g] : ordered_groups(root.get(), "/verification")) {
    VerificationRecord v;
    v.method = name;
    const std::string vp = "/verification/" + name;
    v.features = text_attr(g.get(), "features", vp).value_or("");
    v.matching = text_attr(g.get(), "matching", vp).value_or("");
    v.created = text_attr(g.get(), "created", vp).value_or("");
    Array a = open_array(g.get(), vp, "inliers", H5T_INTEGER);
    expect_shape(a, {nq, -1}, std::to_string(nq) + "xk (one row per query)");
    v.inliers = read_i64(a);
    run.verification.push_back(std::move(v));
  }
}

void RunReader::read_training(RunFile& run) const {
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

}  // namespace stun::run_file
