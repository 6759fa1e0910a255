// stun report: every figure and table of a run file, headless.

#include <cstdlib>
#include <iostream>
#include <memory>

#include "app/args.h"
#include "app/commands.h"
#include "app/derived_args.h"
#include "app/qt_app.h"
#include "app/terminal.h"
#include "core/io/run_file.h"
#include "core/util/error.h"
#include "ui/report/report_writer.h"

namespace stun::cli {

int cmd_report(const Argv& argv) {
  Args a(
      "report", "stun report RUN.h5 --out DIR [options]",
      "Writes every figure of a run file (reliability diagram, per-bin panels, precision-recall,\n"
      "query cleaning, pair galleries, query figures with histogram spread, maps, training\n"
      "curves) as PNG, SVG and PDF into DIR/figures, Table I as CSV, Markdown and LaTeX, the\n"
      "metrics JSON (as 'stun eval --json') and DIR/index.html showing all of it. Headless:\n"
      "uses Qt's offscreen platform when there is no display.",
      {{"out", "DIR", "output folder (created when missing)"},
       {"methods", "LIST", "only these methods of the run file (comma separated)"},
       {"metric", "M",
        "metric of the reliability diagram: r@1 (default), r@5, r@10, mAP@1, mAP@5, "
        "mAP@10, AP"},
       {"bins", "B", "number of uncertainty bins (default: 10, the paper's M = 11 edges)"},
       {"radius", "M", "positive radius in metres (default: the run's)"},
       {"dpi", "D", "PNG resolution in dots per inch (default: 200)"},
       {"examples", "N", "query/top-1 pairs per gallery row (default: 4)"},
       {"platform", "NAME", "Qt platform plugin (default: offscreen when there is no display)"}});
  for (OptionSpec& o : derived_option_specs("every method without a variance of its own"))
    a.add_option(std::move(o));
  if (!a.parse(argv)) return 0;
  if (a.positionals().size() != 1) throw StunError("stun report: give exactly one run file");
  const auto out = a.get("out");
  if (!out) throw StunError("stun report: --out DIR is required");

  ui::ReportOptions opt;
  opt.out = *out;
  opt.source = a.positionals().front();
  const int64_t bins = a.get_int("bins", 10);
  if (bins < 1 || bins > 1000)
    throw StunError("--bins must be between 1 and 1000, got " + std::to_string(bins));
  opt.eval.eval.num_edges = int(bins) + 1;
  if (auto m = a.get("methods")) opt.eval.methods = split_list(*m);
  if (a.has("radius")) opt.eval.radius_m = a.get_double("radius", 10.0);
  opt.metric = MetricSpec::parse(a.get_or("metric", "r@1"));
  opt.dpi = a.get_double("dpi", 200.0);
  if (!(opt.dpi >= 10 && opt.dpi <= 2400))
    throw StunError("--dpi must be between 10 and 2400, got " + a.get_or("dpi", ""));
  const int64_t examples = a.get_int("examples", 4);
  if (examples < 1 || examples > 20)
    throw StunError("--examples must be between 1 and 20, got " + std::to_string(examples));
  opt.gallery_pairs = int(examples);

  // Like the GUI: the figures need no descriptors (gigabytes at scale).
  RunFile run = read_run_file(opt.source, viewing_options());
  const DerivedOptions derived = derived_options(a);
  add_derived(run, derived, std::cout);
  auto app = make_application(a.get_or("platform", ""));
  TerminalProgress bar;
  const ui::ReportSummary s = ui::write_report(run, opt, bar.context());
  bar.finish();
  std::cout << "report: " << (opt.out / "index.html").string() << " (" << s.num_figures
            << " figures as PNG, SVG and PDF; Table I as CSV, Markdown, LaTeX; metrics.json)\n";
  for (const auto& n : s.notes) std::cout << "note: " << n << "\n";
  if (!s.missing_images.empty()) {
    std::cout << "missing images: " << s.missing_images.size()
              << " (placeholders drawn; listed in index.html), e.g. " << s.missing_images.front()
              << "\n";
  }
  return 0;
}

}  // namespace stun::cli
