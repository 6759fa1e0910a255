#pragma once
// The headless report (`stun report`): every figure of a run file as PNG,
// SVG and PDF, Table I as CSV, Markdown and LaTeX, the metrics JSON, and an
// index.html showing it all. The figures come from the chart builders the
// GUI shows (ui/charts), so a figure in the report is the figure on screen.
// Needs a QApplication (the offscreen platform is enough) on this thread.

#include <cstddef>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "core/eval/recognition.h"
#include "core/jobs/decide.h"
#include "core/jobs/evaluate_run.h"
#include "core/jobs/nuisance_analysis.h"
#include "core/util/progress.h"
#include "ui/charts/figure.h"

namespace stun::ui {

struct ReportOptions {
  std::filesystem::path out;  // folder; created when missing
  EvaluateRunOptions eval;    // methods, bins, radius
  MetricSpec metric;          // metric of the reliability diagram (default r@1)
  double dpi = 200.0;         // PNG resolution
  int gallery_pairs = 4;      // pairs per gallery row, queries per query-figure row
  std::string source;         // the run file's path, shown in the header
  bool force = false;         // replace another command's or unrecorded files (output_set.h)
  // The accept thresholds (core/jobs/decide.h): calibrated on this run (the
  // validation split, its derived methods added as the run's), or, when
  // null, on random halvings of the run's own queries.
  const RunFile* calibration = nullptr;
  std::string calibration_source;  // its path, for the page
  DecideOptions decide;
};

// Every figure of a run with the notes and missing images found on the way.
struct ReportFigures {
  EvaluatedRun evaluated;
  AttributeCorrelations correlations;            // of each uncertainty with the query attributes
  std::vector<std::unique_ptr<Figure>> figures;  // names are unique file stems
  std::vector<std::string> notes;                // figures left out, and why
  std::vector<std::string> missing_images;       // sorted, unique
};

// Evaluates the run and builds every figure (for the report, or for the
// GUI's "export all figures"). Throws StunError for unknown methods or a
// metric that was not evaluated.
ReportFigures build_report_figures(const RunFile& run, const ReportOptions& opt,
                                   const JobContext& ctx = {});

struct ReportSummary {
  std::vector<std::filesystem::path> files;  // every file written, relative to out
  std::vector<std::string> notes;
  std::vector<std::string> missing_images;
  int num_figures = 0;
};

// Writes the whole report into opt.out; every file atomically.
ReportSummary write_report(const RunFile& run, const ReportOptions& opt,
                           const JobContext& ctx = {});

// A name safe as a file stem: letters, digits, '-', '_' and '.' kept, the
// rest replaced by '_'; at most kMaxStem bytes (a longer name keeps its
// start and a hash of the whole, so a figure named after a 300-character
// method still fits a file name with its extension and the atomic writer's
// temporary suffix).
inline constexpr size_t kMaxStem = 120;
std::string file_stem(const std::string& name);

}  // namespace stun::ui
