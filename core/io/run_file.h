#pragma once
// The project's run file (HDF5, docs/formats.md "Run file"): one dataset split evaluated by
// one or more methods. Readable from Python with h5py.

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "core/eval/knn.h"
#include "core/eval/positives.h"
#include "core/io/place_dataset.h"

namespace stun {

struct MethodRecord {
  std::string name;
  // Stored kinds: stun|teacher|mc_dropout|pfe|pfe_mls|btl|external. In
  // memory only: "derived", a training-free uncertainty of another method's
  // ranking (core/jobs/derived_methods.h), never written to a file.
  std::string kind = "external";
  std::string backbone, loss, checkpoint, notes;
  // A training warning the checkpoint carried (the student's collapse of its
  // uncertainty); empty for none.
  std::string warning;
  int64_t input_size = 0;
  MatrixF db_mu, q_mu;              // Ndb x D, Nq x D (may be empty when not loaded)
  MatrixF db_sigma_sq, q_sigma_sq;  // Ndb x Ds, Nq x Ds; 0 columns when Ds = 0
  Retrieval retrieval;              // preds Nq x K, dists Nq x K

  // Dimensions as stored (valid also when descriptors were not loaded).
  int64_t dim = 0;        // D
  int64_t sigma_dim = 0;  // Ds (0 for a deterministic model)

  // A derived method: the method whose ranking it shares (`retrieval` is a
  // copy of that method's), and its per-query scalar uncertainty (Nq values,
  // used as is, without a reduction). No descriptors or variances.
  std::string base;
  std::vector<double> q_u;
  // A derived method whose first `reranked_k` matches per query are the
  // base's top-k re-ordered (`<base>:rerank`); deeper ranks keep the base's
  // order. 0 for every other method.
  int64_t reranked_k = 0;
  bool is_derived() const { return kind == "derived"; }
};

// Geometric verification of a stored method's top-k (docs/formats.md,
// "Geometric verification"; core/jobs/verify_job.h): per query and rank, the inlier
// count of the robust fit between the query and that match, -1 where an
// image could not be read. Stored at /verification/<method>/inliers.
struct VerificationRecord {
  std::string method;       // the stored method whose ranking was verified
  std::string features;     // the extractor's settings (FeatureOptions::describe)
  std::string matching;     // the matching and fit's settings (MatchOptions::describe)
  std::string created;      // ISO 8601
  MatrixI64 inliers;        // Nq x k, k at most the method's K; -1: an image missing
  int64_t missing() const;  // pairs recorded as -1
};

// Per-epoch curves of a training run: named series of equal length
// ("epoch", "loss", "recall@1", "sigma_sq_mean", ...).
struct TrainingCurves {
  std::string name;
  std::vector<std::pair<std::string, std::vector<double>>> series;
};

struct RunFile {
  std::string created;  // ISO 8601, set by the writer when empty
  std::string tool;     // "stun-studio <version>"
  PlaceDataset dataset;
  double radius_m = 10.0;  // radius the positives were computed at
  Positives positives;
  std::vector<MethodRecord> methods;
  std::vector<TrainingCurves> training;
  std::vector<VerificationRecord> verification;  // at most one per stored method

  const MethodRecord* find_method(const std::string& name) const;
  const VerificationRecord* find_verification(const std::string& method) const;
};

// Validates, then writes atomically (temporary file + rename). Derived
// methods are not written: they are recomputed whenever a run is opened. A
// run whose `created` is empty is stored as made now (utc_now_iso8601).
void write_run_file(const std::filesystem::path& path, const RunFile& run);

struct RunReadOptions {
  // RunReadOptions{false}: shapes only.
  RunReadOptions(bool load = true)
      : load_descriptors(load) {}  // NOLINT(google-explicit-constructor)
  bool load_descriptors = true;    // db_mu/q_mu/sigma: false reads shapes only
  // With load_descriptors false: still read q_sigma_sq (the per-query
  // uncertainty, Nq x Ds, small beside the descriptors), and read everything
  // for methods of these kinds (pfe_mls, whose L2 distances need its means).
  // What the GUI opens a run with: at Pittsburgh250k size the descriptors
  // are gigabytes that no view shows.
  bool load_query_variances = false;
  std::vector<std::string> descriptor_kinds;
};

// How the GUI and `stun report` open a run: no descriptors, the query
// variances, pfe_mls methods whole.
inline RunReadOptions viewing_options() {
  RunReadOptions ro;
  ro.load_descriptors = false;
  ro.load_query_variances = true;
  ro.descriptor_kinds = {"pfe_mls"};
  return ro;
}

// Reads and validates; throws StunError naming the file and the dataset at
// fault on anything missing, mis-shaped or damaged. Never crashes.
RunFile read_run_file(const std::filesystem::path& path, const RunReadOptions& opt = {});

// Whether the file starts with the HDF5 signature and has format="stun-run".
bool is_run_file(const std::filesystem::path& path);

// Consistency of a run in memory (the writer and reader both call it).
void validate_run(const RunFile& run, const std::string& what);

}  // namespace stun
