#include "core/io/metrics_json.h"

#include <cmath>

#include "core/util/atomic_file.h"
#include "core/util/json_text.h"

namespace stun {
namespace {

using json = nlohmann::ordered_json;

// JSON has no NaN: an empty bin's value is written as null.
json number_or_null(double v) { return std::isnan(v) ? json(nullptr) : json(v); }

json array_of(const std::vector<double>& v) {
  json a = json::array();
  for (double x : v) a.push_back(number_or_null(x));
  return a;
}

json calibration_json(const CalibrationSet& set, bool with_bins) {
  json j;
  json ece = json::object(), mce = json::object();
  for (const auto& c : set.metrics) {
    ece[c.metric.name()] = c.ece;
    mce[c.metric.name()] = c.mce;
  }
  j["ece"] = ece;
  j["mce"] = mce;
  if (with_bins) {
    j["bins"] = {{"edges", set.bins.edges},
                 {"counts", set.bins.counts()},
                 {"confidence", set.bins.confidence}};
    if (set.bins.kind == BinningKind::Zoomed) {
      j["bins"]["zoom_k"] = set.bins.zoom_k;
      j["bins"]["left_out"] = set.bins.left_out;
    }
    if (!set.metrics.empty()) j["bins"]["target"] = array_of(set.metrics.front().target);
    for (const auto& c : set.metrics) j["bins"][c.metric.name()] = array_of(c.per_bin);
  }
  return j;
}

json method_json(const MethodEvaluation& e) {
  json m;
  json recall = json::object(), map = json::object();
  for (int n : e.n_values) {
    recall[std::to_string(n)] = e.recall.at(n);
    map[std::to_string(n)] = e.map.at(n);
  }
  m["recall"] = recall;
  m["map"] = map;
  m["ap"] = e.pr.ap;
  m["ap_ranked"] = e.ap_ranked;
  m["pr_curve"] = {
      {"recall", e.pr.recall}, {"precision", e.pr.precision}, {"thresholds", e.pr.thresholds}};
  m["decision"] = {{"ranked_by", e.decision_by_distance ? "top-1 distance" : "uncertainty"},
                   {"auc_pr", e.decision.auc_pr},
                   {"auroc", number_or_null(e.decision.auroc)},
                   {"recall_at_100p", e.decision.recall_at_100p},
                   {"precision_at_r0", e.decision.precision_at_r0},
                   {"ep", e.decision.ep},
                   {"num_correct", e.decision.num_correct}};
  if (!e.has_uncertainty) return m;

  const json headline = calibration_json(e.calibration, true);
  m["ece"] = headline["ece"];
  m["mce"] = headline["mce"];
  m["bins"] = headline["bins"];
  m["bins"]["kind"] = to_string(e.calibration.bins.kind);
  m["bins"]["confidence_kind"] =
      e.calibration.confidence == ConfidenceKind::Rank ? "rank" : "value";
  m["variants"] = {{"equal_mass", calibration_json(e.equal_mass, true)},
                   {"value_confidence", calibration_json(e.value_conf, false)}};
  m["cleaning"] = {{"fractions", e.cleaning.fractions}, {"recall@1", e.cleaning.recall1},
                   {"oracle", e.cleaning.oracle},       {"improvement", e.cleaning.improvement},
                   {"ausc", e.cleaning.ausc},           {"ause", e.cleaning.ause}};
  return m;
}

}  // namespace

nlohmann::ordered_json metrics_to_json(const MetricsDatasetInfo& ds,
                                       const std::vector<NamedEvaluation>& methods) {
  json j;
  j["dataset"] = {{"name", ds.name},
                  {"split", ds.split},
                  {"radius_m", ds.radius_m},
                  {"num_queries", ds.num_queries},
                  {"num_evaluated", ds.num_evaluated},
                  {"num_culled", ds.num_culled}};
  json ms = json::object();
  for (const auto& m : methods) {
    json one;
    if (!m.derived_from.empty()) one["derived_from"] = m.derived_from;
    one.update(method_json(*m.eval));
    ms[m.name] = one;
  }
  j["methods"] = ms;
  return j;
}

void write_metrics_json(const std::filesystem::path& path, const nlohmann::ordered_json& j) {
  write_text_atomically(path, json_text(j, 2) + "\n");
}

}  // namespace stun
