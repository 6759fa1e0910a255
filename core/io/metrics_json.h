#pragma once
// The metrics JSON of docs/formats.md "Metrics JSON" (`stun eval --json`):
// fractions in [0, 1].

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/eval/evaluation.h"

namespace stun {

struct MetricsDatasetInfo {
  std::string name, split;
  double radius_m = 10.0;
  int64_t num_queries = 0, num_evaluated = 0, num_culled = 0;
};

struct NamedEvaluation {
  std::string name;
  const MethodEvaluation* eval = nullptr;
  std::string derived_from;  // a derived method's base method ("" otherwise)
};

nlohmann::ordered_json metrics_to_json(const MetricsDatasetInfo& ds,
                                       const std::vector<NamedEvaluation>& methods);

// Pretty-printed, atomically.
void write_metrics_json(const std::filesystem::path& path, const nlohmann::ordered_json& j);

}  // namespace stun
