// The report's figures (report_writer.h): build_report_figures evaluates the
// run and builds every figure in the report's order, phase by phase: the
// checks and notes on the methods, each method's figures, the attribute
// scatters, method against method, the training curves, then unique names.

#include <QChart>

#include <algorithm>
#include <cmath>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "core/jobs/figure_data.h"
#include "core/jobs/nuisance_analysis.h"
#include "core/util/error.h"
#include "ui/charts/attribute_charts.h"
#include "ui/charts/calibration_charts.h"
#include "ui/charts/curve_charts.h"
#include "ui/charts/gallery.h"
#include "ui/charts/map_chart.h"
#include "ui/charts/method_data.h"
#include "ui/report/report_writer.h"

namespace stun::ui {
namespace {

bool metric_evaluated(const MethodEvaluation& e, const MetricSpec& m) {
  return e.calibration.find(m) != nullptr;
}

// Gives each figure a unique, file-safe name.
void unique_names(std::vector<std::unique_ptr<Figure>>& figures) {
  std::set<std::string> used;
  for (auto& f : figures) {
    const std::string base = file_stem(f->name().toStdString());
    std::string name = base;
    for (int i = 2; used.count(name); ++i) name = base + "_" + std::to_string(i);
    used.insert(name);
    f->set_name(QString::fromStdString(name));
  }
}

// Throws unless opt.metric was evaluated for every method with a variance;
// notes each method without one, and a run without any.
void check_methods(const std::vector<MethodData>& methods, const std::vector<MethodData>& uncertain,
                   const ReportOptions& opt, std::vector<std::string>& notes) {
  for (const auto& m : uncertain) {
    if (!metric_evaluated(*m.eval, opt.metric)) {
      throw StunError("--metric " + opt.metric.name() +
                      " was not evaluated (the N values are 1, 5, 10 unless changed)");
    }
  }
  for (const auto& m : methods) {
    if (!m.eval->has_uncertainty) {
      notes.push_back("Method '" + m.name.toStdString() +
                      "' has no variance (Ds = 0): it has no calibration figures, query "
                      "cleaning curve, gallery or query figure; its map shows correctness.");
    }
  }
  if (uncertain.empty()) {
    notes.emplace_back(
        "No method in this run has a variance (Ds = 0), so there are no calibration figures "
        "(reliability diagram, per-bin panels), no query cleaning curve and no galleries.");
  }
}

// The "figures" progress: a stop point and one step per figure counted in
// `total`.
struct FigureSteps {
  const JobContext& ctx;
  int total;
  int done = 0;

  void operator()() {
    ctx.check_stop();
    ctx.report("figures", ++done, total);
  }
};

// The calibration figures, the precision-recall, cleaning and decision
// curves, the galleries and the maps, each with its step.
void add_method_figures(std::vector<std::unique_ptr<Figure>>& figs, const RunFile& run,
                        const ReportOptions& opt, const std::vector<MethodData>& methods,
                        const std::vector<MethodData>& uncertain, const std::vector<double>& hs,
                        MissingImages& missing, FigureSteps& step) {
  if (!uncertain.empty()) {
    figs.push_back(make_reliability_figure(uncertain, opt.metric));
    step();
    for (const auto& m : uncertain) {
      figs.push_back(make_bin_panel_figure(m));
      step();
    }
  }
  figs.push_back(make_pr_figure(methods));
  step();
  if (!uncertain.empty()) {
    figs.push_back(make_cleaning_figure(uncertain));
    step();
    figs.push_back(make_decision_figure(uncertain));
    step();
  }
  for (const auto& m : uncertain) {
    if (!m.record) continue;
    figs.push_back(make_pair_gallery(m, run, opt.gallery_pairs, &missing));
    step();
    figs.push_back(make_query_figure(m, run, hs, opt.gallery_pairs, &missing));
    step();
  }
  for (const auto& m : methods) {
    figs.push_back(make_map_figure(m, run));
    step();
  }
}

// The nuisance scatter of each uncertainty against the number attribute
// it follows most closely (|Spearman's rho|), when the run has any.
void add_attribute_figures(std::vector<std::unique_ptr<Figure>>& figs, const RunFile& run,
                           const std::vector<MethodData>& uncertain,
                           const AttributeCorrelations& corr) {
  for (const auto& m : uncertain) {
    const std::string name = m.name.toStdString();
    const auto row = std::find_if(corr.rows.begin(), corr.rows.end(),
                                  [&](const NuisanceRow& r) { return r.method == name; });
    if (row == corr.rows.end()) continue;
    const Attribute* best = nullptr;
    double best_rho = -1;
    for (size_t i = 0; i < corr.attributes.size(); ++i) {
      const Attribute* a = find_attribute(run.dataset.q_attributes, corr.attributes[i]);
      const double r = std::fabs(row->rho[i]);
      if (a && !a->is_text() && std::isfinite(r) && r > best_rho) best = a, best_rho = r;
    }
    if (best) figs.push_back(make_attribute_figure(m, *best));
  }
}

// Method against method: the first uncertainty against each other one.
void add_versus_figures(ReportFigures& out, const std::vector<MethodData>& uncertain) {
  auto& figs = out.figures;
  for (size_t i = 1; i < uncertain.size(); ++i) {
    try {
      const MethodComparison c = compare_methods(*uncertain[0].eval, *uncertain[i].eval);
      figs.push_back(make_versus_figure(uncertain[0], uncertain[i], c));
    } catch (const StunError& e) {
      out.notes.push_back(std::string("No scatter of ") + uncertain[0].name.toStdString() +
                          " against " + uncertain[i].name.toStdString() + ": " + e.what());
    }
  }
}

// Each training run's curves, with its step; a note for one without a series.
void add_training_figures(ReportFigures& out, const RunFile& run, FigureSteps& step) {
  auto& figs = out.figures;
  for (const auto& t : run.training) {
    auto f = make_training_figure(t);
    if (f->charts().empty()) {
      out.notes.push_back("Training curves '" + t.name + "' hold no series to draw.");
    } else {
      figs.push_back(std::move(f));
    }
    step();
  }
}

}  // namespace

ReportFigures build_report_figures(const RunFile& run, const ReportOptions& opt,
                                   const JobContext& ctx) {
  ReportFigures out;
  out.evaluated = evaluate_run(run, opt.eval, ctx);
  const std::vector<MethodData> methods = method_data(run, out.evaluated);
  const std::vector<MethodData> uncertain = with_uncertainty(methods);
  check_methods(methods, uncertain, opt, out.notes);

  MissingImages missing;
  std::vector<double> hs;
  if (!uncertain.empty()) {
    const QueryImageStats stats =
        query_image_stats(run.dataset, out.evaluated.methods.front().second.queries, ctx);
    hs = stats.hs;
    missing.insert(missing.end(), stats.missing.begin(), stats.missing.end());
  }

  int total = 2 + int(uncertain.size()) * 3 + int(methods.size()) + int(run.training.size()) +
              (uncertain.empty() ? 0 : 2);
  FigureSteps step{ctx, total};
  add_method_figures(out.figures, run, opt, methods, uncertain, hs, missing, step);
  out.correlations = attribute_correlations(run);
  add_attribute_figures(out.figures, run, uncertain, out.correlations);
  add_versus_figures(out, uncertain);
  add_training_figures(out, run, step);
  ctx.report("figures", total, total);
  unique_names(out.figures);
  std::sort(missing.begin(), missing.end());
  missing.erase(std::unique(missing.begin(), missing.end()), missing.end());
  out.missing_images = std::move(missing);
  return out;
}

}  // namespace stun::ui
