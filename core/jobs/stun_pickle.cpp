#include "core/jobs/stun_pickle.h"

#include <algorithm>
#include <cstring>

#include "core/eval/knn.h"
#include "core/eval/positives.h"
#include "core/io/dataset_folder.h"
#include "core/io/structure_file.h"
#include "core/torchio/numpy_pickle.h"
#include "core/util/error.h"

namespace stun {
namespace {

const char* const kObjectNames[] = {"mu_q",  "mu_db", "sigma_q",  "sigma_db", "preds",
                                    "dists", "gt",    "whole_mu", "whole_var"};

std::string label(size_t i) {
  return "object " + std::to_string(i + 1) + " (" + kObjectNames[i] + ")";
}

// A 2-D (or, for a variance, 1-D: one value per row) C-order array.
template <class T>
Matrix<T> matrix_of(const NumpyArray& a, const std::string& dtype, const std::string& what,
                    bool allow_1d = false) {
  if (a.dtype != dtype) throw StunError(what + " has dtype " + a.dtype + ", expected " + dtype);
  if (!(a.shape.size() == 2 || (allow_1d && a.shape.size() == 1)))
    throw StunError(what + " has shape " + a.shape_text() + ", expected 2 dimensions");
  Matrix<T> m;
  m.rows = a.shape[0];
  m.cols = a.shape.size() == 2 ? a.shape[1] : 1;
  m.data.resize(size_t(m.rows * m.cols));
  if (!a.fortran || m.rows <= 1 || m.cols <= 1) {
    std::memcpy(m.data.data(), a.bytes.data(), m.data.size() * sizeof(T));
  } else {
    const T* src = reinterpret_cast<const T*>(a.bytes.data());
    for (int64_t r = 0; r < m.rows; ++r)
      for (int64_t c = 0; c < m.cols; ++c) m(r, c) = src[size_t(c * m.rows + r)];
  }
  return m;
}

std::vector<int64_t> int_vector(const NumpyArray& a, const std::string& what) {
  if (a.dtype != "<i8" && a.dtype != "<i4")
    throw StunError(what + " has dtype " + a.dtype + ", expected int64");
  if (a.shape.size() != 1)
    throw StunError(what + " has shape " + a.shape_text() + ", expected 1-D");
  std::vector<int64_t> v(size_t(a.numel()));
  for (size_t k = 0; k < v.size(); ++k) {
    if (a.dtype == "<i8") {
      std::memcpy(&v[k], a.bytes.data() + 8 * k, 8);
    } else {
      int32_t x;
      std::memcpy(&x, a.bytes.data() + 4 * k, 4);
      v[k] = x;
    }
  }
  return v;
}

bool rows_equal(const MatrixF& a, int64_t ra, const MatrixF& b, int64_t rb) {
  return std::memcmp(a.row(ra), b.row(rb), size_t(a.cols) * sizeof(float)) == 0;
}

}  // namespace

StunPickle read_stun_pickle(const std::filesystem::path& path) {
  const std::string f = path.string();
  const std::vector<PickledObject> objs = read_pickle_stream(path, 64);
  if (objs.size() < 9)
    throw StunError(f + ": holds " + std::to_string(objs.size()) +
                    " pickled objects; a STUN result pickle has nine (mu_q, mu_db, sigma_q, "
                    "sigma_db, preds, dists, gt, whole_mu, whole_var)");
  for (size_t i = 0; i < 9; ++i) {
    if (!objs[i].is_array)
      throw StunError(f + ": " + label(i) + " is " + objs[i].description + ", not a numpy array");
  }
  StunPickle p;
  auto where = [&](size_t i) { return f + ": " + label(i); };
  p.mu_q = matrix_of<float>(objs[0].array, "<f4", where(0));
  p.mu_db = matrix_of<float>(objs[1].array, "<f4", where(1));
  p.sigma_q = matrix_of<float>(objs[2].array, "<f4", where(2), true);
  p.sigma_db = matrix_of<float>(objs[3].array, "<f4", where(3), true);
  p.preds = matrix_of<int64_t>(objs[4].array, "<i8", where(4));
  p.dists = matrix_of<float>(objs[5].array, "<f4", where(5));
  const NumpyArray& gt = objs[6].array;
  if (!gt.is_object() || gt.shape.size() != 1)
    throw StunError(where(6) + " is an array of dtype " + gt.dtype + " and shape " +
                    gt.shape_text() + ", expected a 1-D object array of int64 arrays");
  for (size_t q = 0; q < gt.objects.size(); ++q)
    p.gt.push_back(int_vector(gt.objects[q], where(6) + " element " + std::to_string(q)));
  p.whole_mu = matrix_of<float>(objs[7].array, "<f4", where(7));
  p.whole_var = matrix_of<float>(objs[8].array, "<f4", where(8), true);

  const int64_t nq = p.mu_q.rows, d = p.mu_q.cols;
  auto need = [&](bool ok, size_t i, const std::string& what) {
    if (!ok) throw StunError(where(i) + " " + what);
  };
  need(p.mu_db.cols == d, 1,
       "has D = " + std::to_string(p.mu_db.cols) + " but mu_q has " + std::to_string(d));
  need(p.sigma_q.rows == nq, 2,
       "has " + std::to_string(p.sigma_q.rows) + " rows, mu_q " + std::to_string(nq));
  need(p.sigma_db.rows == p.mu_db.rows, 3,
       "has " + std::to_string(p.sigma_db.rows) + " rows, mu_db " + std::to_string(p.mu_db.rows));
  need(p.sigma_db.cols == p.sigma_q.cols, 3,
       "has " + std::to_string(p.sigma_db.cols) + " columns, sigma_q " +
           std::to_string(p.sigma_q.cols));
  need(p.preds.rows == nq, 4,
       "has " + std::to_string(p.preds.rows) + " rows, mu_q " + std::to_string(nq));
  need(p.dists.rows == nq && p.dists.cols == p.preds.cols, 5,
       "has shape " + p.dists.shape() + ", preds " + p.preds.shape());
  need(int64_t(p.gt.size()) == nq, 6,
       "has " + std::to_string(p.gt.size()) + " entries, mu_q " + std::to_string(nq) + " rows");
  need(p.whole_mu.cols == d, 7,
       "has D = " + std::to_string(p.whole_mu.cols) + ", mu_q " + std::to_string(d));
  need(p.whole_var.rows == p.whole_mu.rows && p.whole_var.cols == p.sigma_q.cols, 8,
       "has shape " + p.whole_var.shape() + ", expected " + std::to_string(p.whole_mu.rows) + "x" +
           std::to_string(p.sigma_q.cols));
  const std::pair<const MatrixF*, size_t> floats[] = {{&p.mu_q, 0},     {&p.mu_db, 1},
                                                      {&p.sigma_q, 2},  {&p.sigma_db, 3},
                                                      {&p.whole_mu, 7}, {&p.whole_var, 8}};
  for (const auto& [m, i] : floats) require_finite(*m, f + ": " + label(i));
  return p;
}

namespace {

// The pickle's database and whole_* rows against the structure file's image counts.
void check_image_counts(const StunPickle& p, int64_t ndb, int64_t nq, const std::string& both) {
  if (p.mu_db.rows != ndb)
    throw StunError(both + ": the pickle's mu_db has " + std::to_string(p.mu_db.rows) +
                    " rows but the structure file has " + std::to_string(ndb) +
                    " database images: a different split or dataset");
  if (p.whole_mu.rows != ndb + nq)
    throw StunError(both + ": the pickle's whole_mu has " + std::to_string(p.whole_mu.rows) +
                    " rows but the structure file has " + std::to_string(ndb) + " + " +
                    std::to_string(nq) + " images: a different split or structure file");
}

// The pickle's queries (those with a positive) against the structure file's
// within the radius.
void check_query_count(const StunPickle& p, const std::vector<int64_t>& evaluated, double radius,
                       const std::string& both) {
  if (int64_t(evaluated.size()) != p.mu_q.rows)
    throw StunError(both + ": the pickle holds " + std::to_string(p.mu_q.rows) +
                    " queries with a positive but the structure file has " +
                    std::to_string(evaluated.size()) + " within " + std::to_string(int(radius)) +
                    " m (sqrt(nonTrivPosDistSqThr)): a different split or structure file");
}

// mu_db and mu_q are whole_mu's rows of the database and of the evaluated
// queries, in order.
void check_descriptor_rows(const StunPickle& p, const std::vector<int64_t>& evaluated, int64_t ndb,
                           const std::string& both) {
  for (int64_t i = 0; i < ndb; ++i) {
    if (!rows_equal(p.mu_db, i, p.whole_mu, i))
      throw StunError(
          both + ": mu_db row " + std::to_string(i) +
          " differs from whole_mu's: whole_mu does not start with the database (a different split "
          "or structure file?)");
  }
  for (size_t i = 0; i < evaluated.size(); ++i) {
    if (!rows_equal(p.mu_q, int64_t(i), p.whole_mu, ndb + evaluated[i]))
      throw StunError(
          both + ": mu_q row " + std::to_string(i) + " is not query " +
          std::to_string(evaluated[i]) +
          "'s descriptor in whole_mu: the culled queries do not map back in order (a different "
          "split or structure file?)");
  }
}

void check_preds_in_range(const StunPickle& p, int64_t ndb, const std::string& both) {
  for (int64_t v : p.preds.data) {
    if (v < 0 || v >= ndb)
      throw StunError(both + ": preds holds database index " + std::to_string(v) +
                      ", outside [0, " + std::to_string(ndb) + ")");
  }
}

// The pickle's positives (gt) against the structure file's: most differing
// is an error, a few a note in `import`.
void compare_positives(const StunPickle& p, const Positives& pos,
                       const std::vector<int64_t>& evaluated, double radius,
                       const std::string& both, StunPickleImport& import) {
  size_t differ = 0;
  for (size_t i = 0; i < evaluated.size(); ++i) {
    std::vector<int64_t> g = p.gt[i];
    std::sort(g.begin(), g.end());
    const std::vector<int64_t> mine(pos.begin(evaluated[i]), pos.end(evaluated[i]));
    if (g != mine) ++differ;
  }
  // Positives are the structure file's positions seen by STUN's own code:
  // a few may differ (a radius computed in float32, say); most differing
  // means the positions are another split's.
  if (2 * differ > evaluated.size())
    throw StunError(
        both + ": the pickle's positives (gt) differ from the structure file's within " +
        std::to_string(int(radius)) + " m for " + std::to_string(differ) + " of " +
        std::to_string(evaluated.size()) + " queries: a different split or structure file");
  if (differ > 0)
    import.notes.push_back(std::to_string(differ) + " of " + std::to_string(evaluated.size()) +
                           " queries have other positives in the pickle's gt than within " +
                           std::to_string(int(radius)) +
                           " m in the structure file; the run uses the structure file's");
}

// Every query's descriptor and variance: whole_*'s rows after the database.
void copy_query_rows(const StunPickle& p, int64_t nq, int64_t ndb, MethodRecord& m) {
  m.q_mu = MatrixF(nq, p.whole_mu.cols);
  m.q_sigma_sq = MatrixF(nq, p.whole_var.cols);
  for (int64_t q = 0; q < nq; ++q) {
    std::memcpy(m.q_mu.row(q), p.whole_mu.row(ndb + q), size_t(m.q_mu.cols) * sizeof(float));
    std::memcpy(m.q_sigma_sq.row(q), p.whole_var.row(ndb + q),
                size_t(m.q_sigma_sq.cols) * sizeof(float));
  }
}

// The pickle's own top-K into the rows of its (evaluated) queries; returns
// the other queries, the culled ones, ascending.
std::vector<int64_t> copy_pickle_retrieval(const StunPickle& p,
                                           const std::vector<int64_t>& evaluated, int64_t nq,
                                           Retrieval& retrieval) {
  const int64_t k = p.preds.cols;
  retrieval.preds = MatrixI64(nq, k);
  retrieval.dists = MatrixF(nq, k);
  std::vector<char> have(size_t(nq), 0);
  for (size_t i = 0; i < evaluated.size(); ++i) {
    const int64_t q = evaluated[i];
    std::memcpy(retrieval.preds.row(q), p.preds.row(int64_t(i)), size_t(k) * sizeof(int64_t));
    std::memcpy(retrieval.dists.row(q), p.dists.row(int64_t(i)), size_t(k) * sizeof(float));
    have[size_t(q)] = 1;
  }
  std::vector<int64_t> culled;
  for (int64_t q = 0; q < nq; ++q)
    if (!have[size_t(q)]) culled.push_back(q);
  return culled;
}

// An exact kNN of depth k for the culled queries, into their rows of m's retrieval.
void rank_culled_queries(const std::vector<int64_t>& culled, int64_t k, MethodRecord& m,
                         const JobContext& ctx) {
  if (culled.empty()) return;
  MatrixF cq(int64_t(culled.size()), m.q_mu.cols);
  for (size_t i = 0; i < culled.size(); ++i)
    std::memcpy(cq.row(int64_t(i)), m.q_mu.row(culled[i]), size_t(cq.cols) * sizeof(float));
  KnnOptions ko;
  ko.k = k;
  const Retrieval r = knn_search(m.db_mu, cq, ko, ctx);
  for (size_t i = 0; i < culled.size(); ++i) {
    std::memcpy(m.retrieval.preds.row(culled[i]), r.preds.row(int64_t(i)),
                size_t(k) * sizeof(int64_t));
    std::memcpy(m.retrieval.dists.row(culled[i]), r.dists.row(int64_t(i)),
                size_t(k) * sizeof(float));
  }
}

// The run's one method: the pickle's descriptors and variances, its own
// top-K for its queries and an exact kNN for the culled ones.
MethodRecord imported_method(const StunPickle& p, const std::vector<int64_t>& evaluated, int64_t nq,
                             int64_t ndb, const std::string& pickle_name,
                             const StunPickleImport& import, const JobContext& ctx) {
  MethodRecord m;
  m.name = import.name;
  m.kind = import.kind;
  m.notes = "imported from " + pickle_name + " (the released STUN evaluation's result pickle)";
  m.db_mu = p.mu_db;
  m.db_sigma_sq = p.sigma_db;
  copy_query_rows(p, nq, ndb, m);
  const std::vector<int64_t> culled = copy_pickle_retrieval(p, evaluated, nq, m.retrieval);
  rank_culled_queries(culled, p.preds.cols, m, ctx);
  m.dim = m.q_mu.cols;
  m.sigma_dim = m.q_sigma_sq.cols;
  return m;
}

}  // namespace

RunFile run_from_stun_pickle(const StunPickle& p, const PlaceDataset& dataset,
                             const std::string& pickle_name, const std::string& structure_name,
                             StunPickleImport& import, const JobContext& ctx) {
  validate_dataset(dataset, structure_name);
  const int64_t ndb = dataset.num_db(), nq = dataset.num_queries();
  const std::string both = pickle_name + " with " + structure_name;
  check_image_counts(p, ndb, nq, both);
  const double radius = dataset.stun_radius();
  const Positives pos = positives_within_radius(dataset.utm_db, dataset.utm_q, radius, ctx);
  const std::vector<int64_t> evaluated = evaluated_queries(pos);
  check_query_count(p, evaluated, radius, both);
  check_descriptor_rows(p, evaluated, ndb, both);
  check_preds_in_range(p, ndb, both);
  compare_positives(p, pos, evaluated, radius, both, import);

  RunFile run;
  run.tool = "the released STUN evaluation (result pickle " + pickle_name + ")";
  run.dataset = dataset;
  run.radius_m = radius;
  run.positives = pos;
  run.methods.push_back(imported_method(p, evaluated, nq, ndb, pickle_name, import, ctx));
  validate_run(run, both);
  return run;
}

RunFile import_stun_pickle(const std::filesystem::path& pickle,
                           const std::filesystem::path& structure,
                           const std::filesystem::path& db_root,
                           const std::filesystem::path& q_root, StunPickleImport& import,
                           const JobContext& ctx) {
  PlaceDataset dataset;
  if (!db_root.empty() || !q_root.empty()) {
    dataset = read_dataset_split(structure, db_root, q_root);
  } else {
    try {
      dataset = read_dataset_split(structure);
    } catch (const StunError&) {
      dataset = read_structure_file(structure);
      import.notes.push_back("no image folders beside " + structure.string() +
                             ": the views draw placeholders (--db-root and --q-root set them)");
    }
  }
  ctx.report("reading the pickle", 0, 1);
  const StunPickle p = read_stun_pickle(pickle);
  ctx.check_stop();
  return run_from_stun_pickle(p, dataset, pickle.string(), structure.string(), import, ctx);
}

}  // namespace stun
