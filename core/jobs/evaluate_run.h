#pragma once
// The evaluation job shared by the CLI and the GUI: build a run from
// descriptors (kNN + positives), and evaluate every method of a run.

#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/eval/evaluation.h"
#include "core/io/metrics_json.h"
#include "core/io/run_file.h"
#include "core/util/progress.h"

namespace stun {

// One method's descriptors before retrieval.
struct MethodDescriptors {
  std::string name = "external";
  std::string kind = "external";
  MatrixF db_mu, q_mu;
  MatrixF db_sigma_sq, q_sigma_sq;  // 0 columns when the method has no variance
};

// Checks shapes and finiteness of descriptors against the dataset; throws
// StunError naming `what` (usually the file the array came from).
void validate_descriptors(const MethodDescriptors& m, const PlaceDataset& d);

// kNN for each method and positives at `radius_m`: a complete run.
RunFile build_run(const PlaceDataset& dataset, std::vector<MethodDescriptors> methods,
                  double radius_m, int64_t k, const JobContext& ctx = {});

struct EvaluateRunOptions {
  EvalOptions eval;
  std::optional<double> radius_m;    // default: the run's own radius
  std::vector<std::string> methods;  // default: all, in file order
};

struct EvaluatedRun {
  MetricsDatasetInfo info;
  Positives positives;  // at info.radius_m
  std::vector<std::pair<std::string, MethodEvaluation>> methods;
  std::map<std::string, std::string> derived_from;  // derived method -> its base

  nlohmann::ordered_json to_json() const;
};

// Positives are recomputed from the UTM positions when the radius differs
// from the run's. Throws StunError for unknown method names.
EvaluatedRun evaluate_run(const RunFile& run, const EvaluateRunOptions& opt = {},
                          const JobContext& ctx = {});

// Each city of a run pooled from several (core/retrieval/pooled_run.h)
// evaluated alone, in partition order; empty for a run that is not pooled.
std::vector<std::pair<std::string, EvaluatedRun>> evaluate_cities(const RunFile& run,
                                                                  const EvaluateRunOptions& opt,
                                                                  const JobContext& ctx = {});

}  // namespace stun
