#include "app/print_metrics.h"

#include <cstdio>

#include "core/eval/table.h"
#include "core/jobs/nuisance_analysis.h"
#include "core/retrieval/pooled_run.h"
#include "core/util/text.h"

namespace stun::cli {

void print_evaluation(std::ostream& out, const EvaluatedRun& run) {
  const auto& i = run.info;
  char buf[256];
  std::snprintf(buf, sizeof buf, "%.3g", i.radius_m);
  out << "dataset " << (i.name.empty() ? "-" : shown(i.name))
      << (i.split.empty() ? "" : " (" + shown(i.split) + ")") << ", radius " << buf
      << " m: " << i.num_queries << " queries, " << i.num_evaluated << " evaluated, "
      << i.num_culled << " culled (no positive within the radius)\n\n";
  std::vector<TableRow> rows;
  for (const auto& m : run.methods) rows.push_back({m.first, &m.second});
  out << format_table_text(rows);

  bool any = false;
  for (const auto& [name, e] : run.methods) {
    if (!e.has_uncertainty) continue;
    if (!any) {
      out << "\nuncertainty (" << to_string(e.calibration.bins.kind)
          << " bins: " << e.calibration.bins.num_bins() << ")\n";
      std::snprintf(buf, sizeof buf, "%-16s %6s %9s %9s %12s %11s %8s %8s\n", "method", "zoom k",
                    "left out", "MCE r@1", "EM ECE r@1", "cleaning +", "AUSC", "AUSE");
      out << buf;
      any = true;
    }
    const Calibration* r1 = e.calibration.find({MetricSpec::Kind::Recall, 1});
    const Calibration* em = e.equal_mass.find({MetricSpec::Kind::Recall, 1});
    const bool zoomed = e.calibration.bins.kind == BinningKind::Zoomed;
    const std::string k = zoomed ? std::to_string(e.calibration.bins.zoom_k) : "-";
    const std::string left = zoomed ? std::to_string(e.calibration.bins.left_out) : "-";
    std::snprintf(buf, sizeof buf, "%-16s %6s %9s %9.3f %12.3f %+11.3f %8.3f %8.3f\n",
                  shown(name).c_str(), k.c_str(), left.c_str(), r1 ? r1->mce : 0.0,
                  em ? em->ece : 0.0, e.cleaning.improvement, e.cleaning.ausc, e.cleaning.ause);
    out << buf;
  }
  if (any) {
    out << "(EM = equal-mass bins, a labelled variant; cleaning + = recall@1 gain after removing "
           "the most uncertain 90%)\n";
  }
}

nlohmann::ordered_json evaluate_and_print(std::ostream& out, const RunFile& run,
                                          const EvaluateRunOptions& opt, const JobContext& ctx,
                                          const std::function<void()>& before_print) {
  const auto cities = evaluate_cities(run, opt, ctx);
  const EvaluatedRun pooled = evaluate_run(run, opt, ctx);
  const AttributeCorrelations corr = attribute_correlations(run);
  if (before_print) before_print();
  nlohmann::ordered_json js = pooled.to_json();
  if (!cities.empty()) {
    nlohmann::ordered_json by_city = nlohmann::ordered_json::object();
    for (const auto& [name, e] : cities) {
      out << "city " << shown(name) << ": ";
      print_evaluation(out, e);
      out << "\n";
      by_city[name] = e.to_json();
    }
    js["cities"] = std::move(by_city);
    out << "pooled, " << cities.size() << " cities (each query ranked within its own city): ";
  }
  print_evaluation(out, pooled);
  if (!corr.empty()) {
    out << "\nSpearman's rho of each uncertainty with the query attributes (rho > 0: more "
           "uncertain where the attribute is larger or the level holds)\n"
        << format_attribute_correlations(corr);
  }
  return js;
}

}  // namespace stun::cli
