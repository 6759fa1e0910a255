// stun demo: the embedded default job. The pipeline (synthetic city ->
// teacher -> STUN student -> run file -> metrics) is core/jobs/demo, which
// the GUI's demo button runs too; this command prints it, then writes the
// report and opens the GUI (when a display exists).

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "app/args.h"
#include "app/commands.h"
#include "app/dataset_args.h"
#include "app/print_metrics.h"
#include "app/qt_app.h"
#include "app/terminal.h"
#include "core/jobs/demo.h"
#include "ui/gui/main_window.h"
#include "ui/report/report_writer.h"

namespace stun::cli {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string minutes(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%d:%02d", int(s) / 60, int(s) % 60);
  return buf;
}

}  // namespace

int cmd_demo(const Argv& argv) {
  Args a("demo", "stun demo [--out DIR] [--no-gui] [--preset cpu] [--set FIELD=VALUE]",
         "The embedded default job: the synthetic city (demo preset: 3,000 database images and\n"
         "1,500 queries per split) -> a teacher trained with the triplet loss -> the STUN student\n"
         "-> the test split embedded with both into DIR/run.h5 (methods 'teacher' and 'stun')\n"
         "-> the metrics table and DIR/metrics.json -> the report in DIR/report -> the GUI.\n"
         "Re-running reuses what is in DIR: finished stages are skipped, an interrupted\n"
         "training (Ctrl-C) resumes where it stopped.",
         {{"out", "DIR", "output folder (default: stun-demo)"},
          {"preset", "NAME", "training preset: cpu (default), tiny or paper"},
          {"set", "FIELD=VALUE", "override a preset field (repeatable)", true},
          {"seed", "S", "seed of the city and of training (default 1)"},
          {"city-preset", "NAME", "synthetic city preset: demo (default), tiny or pitts30k"},
          {"no-report", "", "skip the report"},
          {"no-gui", "", "do not open the GUI at the end (it opens only when a display exists)"}});
  if (!a.parse(argv)) return 0;
  const auto t_start = Clock::now();
  DemoOptions o;
  o.out = a.get_or("out", "stun-demo");
  o.seed = uint64_t(a.get_int("seed", 1));
  o.preset = preset_from_args(a, "cpu");
  o.city_preset = a.get_or("city-preset", "demo");
  const fs::path out = o.out;
  TerminalProgress bar;
  DemoEvents events;
  events.stage = [&](int n, int total, const std::string& what) {
    bar.finish();
    std::cout << "\n[" << n << "/" << total << "] " << what << "\n" << std::flush;
  };
  events.note = [&](const std::string& line) {
    bar.finish();
    std::cout << line << "\n" << std::flush;
  };
  events.teacher_epoch = [&](const EpochRecord& e) {
    bar.finish();
    std::printf("  epoch %2d: loss %.4f, validation recall@1 %.3f, %lld tuples, %.0f s\n",
                e.epoch + 1, e.loss, e.val_recall1, (long long)e.tuples, e.seconds);
    std::fflush(stdout);
  };
  events.student_epoch = [&](const StudentEpoch& e) {
    bar.finish();
    std::printf(
        "  epoch %2d: loss %.4f, validation recall@1 %.3f, ECE_r@1 %.3f, spread %.2g, %.0f s\n",
        e.epoch + 1, e.loss, e.val_recall1, e.val_ece_r1, e.spread, e.seconds);
    std::fflush(stdout);
  };
  const DemoResult demo = run_demo(o, events, bar.context());
  bar.finish();
  const RunFile& run = demo.run;
  const EvaluatedRun& result = demo.evaluated;
  const fs::path& run_path = demo.run_path;
  std::vector<std::pair<std::string, double>> times = demo.times;
  std::cout << "\n";
  print_evaluation(std::cout, result);
  const MethodEvaluation* teacher = nullptr;
  const MethodEvaluation* stun = nullptr;
  for (const auto& [name, m] : result.methods) {
    if (name == "teacher") teacher = &m;
    if (name == "stun") stun = &m;
  }
  if (teacher && stun) {
    const double rt = teacher->recall.at(1), rs = stun->recall.at(1);
    std::printf(
        "\nrecall@1 on the test split: raw pixels %.3f, teacher %.3f (%+.3f), STUN %.3f "
        "(%+.3f against the teacher)\n",
        demo.pixel_recall1, rt, rt - demo.pixel_recall1, rs, rs - rt);
    if (const auto* c = stun->calibration.find({MetricSpec::Kind::Recall, 1}))
      std::printf("STUN ECE_r@1 %.3f\n", c->ece);
    // The question of issue 13: does the learned variance beat what the
    // teacher's ranking says for free?
    std::printf("top-1 AUC-PR (accept when u <= t): STUN sigma^2 %.3f", stun->decision.auc_pr);
    for (const auto& [name, m] : result.methods) {
      if (result.derived_from.count(name) && result.derived_from.at(name) == "teacher")
        std::printf(", %s %.3f", name.c_str(), m.decision.auc_pr);
    }
    std::printf("\n");
  }
  for (const MethodRecord& m : run.methods) {
    if (!m.warning.empty()) std::printf("warning: %s: %s\n", m.name.c_str(), m.warning.c_str());
  }

  // 5. Report and GUI.
  std::unique_ptr<QApplication> app;
  if (!a.has("no-report")) {
    std::cout << "\n[" << kDemoStages + 1 << "/" << kDemoStages + 1 << "] report -> "
              << (out / "report/index.html").string() << "\n"
              << std::flush;
    const auto t0 = Clock::now();
    app = make_application();
    ui::ReportOptions ro;
    ro.out = out / "report";
    ro.source = run_path.string();
    const ui::ReportSummary s = ui::write_report(run, ro, bar.context());
    bar.finish();
    std::cout << s.num_figures << " figures (PNG, SVG, PDF), Table I, metrics.json\n";
    times.push_back({"report", seconds_since(t0)});
  }
  std::cout << "\ntimes:";
  for (const auto& [what, s] : times) std::cout << " " << what << " " << minutes(s) << ";";
  std::cout << " total " << minutes(seconds_since(t_start)) << "\n";
  if (a.has("no-gui")) return 0;
  if (!display_available()) {
    std::cout << "no display: open the results later with 'stun gui " << run_path.string()
              << "' or read " << (out / "report/index.html").string() << "\n";
    return 0;
  }
  std::cout << "opening " << run_path.string() << " in the GUI\n";
  if (!app) app = make_application();
  QApplication::setOrganizationName("STUN Studio");
  QApplication::setApplicationName("stun");
  ui::MainWindow window;
  window.show();
  window.open_file(QString::fromStdString(run_path.string()));
  return QApplication::exec();
}

}  // namespace stun::cli
