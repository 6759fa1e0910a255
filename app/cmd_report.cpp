// stun report: every figure and table of a run file, headless.

#include <cstdlib>
#include <iostream>
#include <memory>

#include "app/commands.h"
#include "app/derived_args.h"
#include "app/qt_app.h"
#include "app/terminal.h"
#include "core/io/run_file.h"
#include "core/util/error.h"
#include "core/util/text.h"
#include "ui/report/report_writer.h"

namespace stun::cli {

namespace {

struct ReportArgs {
  std::string run;  // RUN
  std::string out;
  std::string methods;  // comma separated; empty: every method
  std::string metric = "r@1";
  int bins = 10;
  double radius = 0;  // when --radius is given; else the run's
  double dpi = 200.0;
  int examples = 4;
  std::string platform;
  std::string calibration;
  double alpha = 0.1;
  bool force = false;
  DerivedArgs derived;
  const CLI::App* cmd = nullptr;  // where they were parsed

  // Whether option `option` (without dashes) was given.
  bool has(const std::string& option) const { return given(*cmd, option); }
};

int run_report(const ReportArgs& a) {
  ui::ReportOptions opt;
  opt.out = a.out;
  opt.source = a.run;
  opt.eval.eval.num_edges = a.bins + 1;
  if (a.has("methods")) opt.eval.methods = split_list(a.methods);
  if (a.has("radius")) opt.eval.radius_m = a.radius;
  opt.metric = MetricSpec::parse(a.metric);
  opt.dpi = a.dpi;
  opt.gallery_pairs = a.examples;
  opt.force = a.force;

  // Like the GUI: the figures need no descriptors (gigabytes at scale).
  RunFile run = read_run_file(opt.source, viewing_options());
  const DerivedOptions derived = derived_options(*a.cmd, a.derived);
  add_derived(run, derived, std::cout);
  RunFile calibration;
  if (a.has("calibration")) {
    calibration = read_run_file(a.calibration, viewing_options());
    add_derived(calibration, derived, std::cout);
    opt.calibration = &calibration;
    opt.calibration_source = a.calibration;
  }
  opt.decide.alpha = a.alpha;
  auto app = make_application(a.platform);
  TerminalProgress bar;
  const ui::ReportSummary s = ui::write_report(run, opt, bar.context());
  bar.finish();
  std::cout << "report: " << shown((opt.out / "index.html").string()) << " (" << s.num_figures
            << " figures as PNG, SVG and PDF; Table I as CSV, Markdown, LaTeX; metrics.json)\n";
  for (const auto& n : s.notes) std::cout << "note: " << shown(n) << "\n";
  if (!s.missing_images.empty()) {
    std::cout << "missing images: " << s.missing_images.size()
              << " (placeholders drawn; listed in index.html), e.g. "
              << shown(s.missing_images.front()) << "\n";
  }
  return 0;
}

}  // namespace

Run define_report(CLI::App& cmd) {
  describe(
      cmd,
      "Writes every figure of a run file (reliability diagram, per-bin panels, precision-recall,\n"
      "query cleaning, pair galleries, query figures with histogram spread, maps, training\n"
      "curves) as PNG, SVG and PDF into DIR/figures, Table I as CSV, Markdown and LaTeX, the\n"
      "metrics JSON (as 'stun eval --json') and DIR/index.html showing all of it. Headless:\n"
      "uses Qt's offscreen platform when there is no display.");
  auto a = std::make_shared<ReportArgs>();
  a->cmd = &cmd;
  CliOptions o(cmd);
  o.positional("RUN", a->run, "the run file (.h5)");
  o.text(OptionDoc("out", "DIR", "output folder (created when missing)").must_be_given(), a->out);
  o.text(OptionDoc("methods", "LIST", "only these methods of the run file (comma separated)"),
         a->methods);
  o.text(OptionDoc("metric", "M",
                   "metric of the reliability diagram: r@1, r@5, r@10, mAP@1, mAP@5, mAP@10, AP"),
         a->metric);
  o.integer(OptionDoc("bins", "B", "number of uncertainty bins (the paper's M = B + 1 edges)")
                .in_range(1, 1000),
            a->bins);
  o.real(OptionDoc("radius", "M", "positive radius in metres"), a->radius);
  cmd.get_option("--radius")->default_str("the run's");
  o.real(OptionDoc("dpi", "D", "PNG resolution in dots per inch").in_range(10, 2400), a->dpi);
  o.integer(OptionDoc("examples", "N", "query/top-1 pairs per gallery row").in_range(1, 20),
            a->examples);
  o.flag(OptionDoc("force", "",
                   "replace what DIR holds of another command's output, or files of a report's "
                   "names that stun has no record of writing (a report replaces its own previous "
                   "report whole without it)"),
         a->force);
  o.text(OptionDoc("calibration", "RUN",
                   "the accept thresholds' calibration run: another split of the same dataset, "
                   "the same methods (stun decide)"),
         a->calibration);
  cmd.get_option("--calibration")->default_str("random halvings of RUN's queries");
  o.real(OptionDoc("alpha", "A", "the false discovery rate the accept thresholds guarantee")
             .in_range(1e-6, 0.999999),
         a->alpha);
  o.text(OptionDoc("platform", "NAME", "Qt platform plugin"), a->platform);
  cmd.get_option("--platform")->default_str("offscreen when there is no display");
  describe_derived_args(a->derived, o, "every method without a variance of its own");
  return [a] { return run_report(*a); };
}

}  // namespace stun::cli
