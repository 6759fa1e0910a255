// stun demo: the embedded default job. The pipeline (synthetic city ->
// teacher -> STUN student -> run file -> metrics) is core/jobs/demo, which
// the GUI's demo button runs too; this command prints it, then writes the
// report and opens the GUI (when a display exists).

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "app/commands.h"
#include "app/launcher.h"
#include "app/print_metrics.h"
#include "app/qt_app.h"
#include "app/terminal.h"
#include "core/jobs/demo.h"
#include "core/jobs/library_versions.h"
#include "core/synth/capture.h"
#include "core/util/atomic_file.h"
#include "core/util/clock.h"
#include "core/util/json_text.h"
#include "core/util/threads.h"
#include "ui/gui/main_window.h"
#include "ui/report/report_writer.h"

namespace stun::cli {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;
using StageTimes = std::vector<std::pair<std::string, double>>;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string minutes(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%d:%02d", int(s) / 60, int(s) % 60);
  return buf;
}

// The command line of `stun demo`: DemoOptions (its defaults are the
// options'), the preset by name with its overrides, and what follows the
// pipeline.
struct DemoArgs {
  DemoOptions options;
  std::string preset = options.preset.name;
  std::vector<std::string> overrides;  // --set FIELD=VALUE
  int64_t seed = int64_t(options.seed);
  bool no_report = false;
  bool no_gui = false;
};

// The pipeline's options from the command line.
DemoOptions demo_options(const DemoArgs& a) {
  DemoOptions o = a.options;
  o.seed = uint64_t(a.seed);
  o.preset = preset_with(a.preset, a.overrides);
  return o;
}

// Prints every stage, note and epoch of the pipeline, closing the progress bar first.
DemoEvents print_events(TerminalProgress& bar) {
  DemoEvents events;
  events.stage = [&bar](int n, int total, const std::string& what) {
    bar.finish();
    std::cout << "\n[" << n << "/" << total << "] " << what << "\n" << std::flush;
  };
  events.note = [&bar](const std::string& line) {
    bar.finish();
    std::cout << line << "\n" << std::flush;
  };
  events.teacher_epoch = [&bar](const EpochRecord& e) {
    bar.finish();
    std::printf("  epoch %2d: loss %.4f, validation recall@1 %.3f, %lld tuples, %.0f s\n",
                e.epoch + 1, e.loss, e.val_recall1, (long long)e.tuples, e.seconds);
    std::fflush(stdout);
  };
  events.student_epoch = [&bar](const StudentEpoch& e) {
    bar.finish();
    std::printf(
        "  epoch %2d: loss %.4f, validation recall@1 %.3f, ECE_r@1 %.3f, spread %.2g, %.0f s\n",
        e.epoch + 1, e.loss, e.val_recall1, e.val_ece_r1, e.spread, e.seconds);
    std::fflush(stdout);
  };
  return events;
}

// The metrics table, then teacher against student: recall@1 over raw
// pixels, STUN's calibration and top-1 AUC-PR, and every method's warning.
void print_demo_result(const DemoResult& demo) {
  const EvaluatedRun& result = demo.evaluated;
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
    for (const auto& [name, m] : result.methods) {
      if (name == "teacher:rerank")
        std::printf("the teacher's top-10 re-ranked by inliers: recall@1 %.3f (%+.3f)\n",
                    m.recall.at(1), m.recall.at(1) - rt);
    }
  }
  for (const MethodRecord& m : demo.run.methods) {
    if (!m.warning.empty()) std::printf("warning: %s: %s\n", m.name.c_str(), m.warning.c_str());
  }
}

// Stage 5: the report in OUT/report; adds its time to `times`. Returns the
// Qt application it drew with, for the GUI to reuse.
std::unique_ptr<QApplication> write_demo_report(const DemoResult& demo, const fs::path& out,
                                                TerminalProgress& bar, StageTimes& times) {
  std::cout << "\n[" << kDemoStages + 1 << "/" << kDemoStages + 1 << "] report -> "
            << (out / "report/index.html").string() << "\n"
            << std::flush;
  const auto t0 = Clock::now();
  std::unique_ptr<QApplication> app = make_application();
  ui::ReportOptions ro;
  ro.out = out / "report";
  ro.source = demo.run_path.string();
  ro.calibration = &demo.calibration;
  ro.calibration_source = demo.calibration_path.string();
  const ui::ReportSummary s = ui::write_report(demo.run, ro, bar.context());
  bar.finish();
  std::cout << s.num_figures << " figures (PNG, SVG, PDF), Table I, metrics.json\n";
  times.push_back({"report", seconds_since(t0)});
  return app;
}

void print_times(const StageTimes& times, Clock::time_point t_start) {
  std::cout << "\ntimes:";
  for (const auto& [what, s] : times) std::cout << " " << what << " " << minutes(s) << ";";
  std::cout << " total " << minutes(seconds_since(t_start)) << "\n";
}

// Opens the run file in the GUI when there is a display (reusing `app`, the
// report's, when there is one); else says how to open it later.
int open_in_gui(const fs::path& run_path, const fs::path& out, std::unique_ptr<QApplication> app) {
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

// This machine in a line: the CPU's model, the cores and the memory.
std::string machine_description() {
  std::string model = "unknown CPU", line;
  std::ifstream cpu("/proc/cpuinfo");
  while (std::getline(cpu, line))
    if (line.rfind("model name", 0) == 0 && line.find(':') != std::string::npos) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  double gib = 0;
  std::ifstream mem("/proc/meminfo");
  while (std::getline(mem, line))
    if (line.rfind("MemTotal:", 0) == 0) gib = std::stod(line.substr(9)) / (1024.0 * 1024.0);
  char buf[64];
  std::snprintf(buf, sizeof buf, ", %u cores, %.0f GiB", std::thread::hardware_concurrency(), gib);
  return model + buf;
}

// OUT/demo.json: what the run was and how long each stage took, beside
// metrics.json, so a table of the demo is written from the run's own files
// (scripts/demo_table.py), never typed.
void write_demo_summary(const DemoArgs& a, const DemoResult& demo, const StageTimes& times,
                        double total_seconds) {
  nlohmann::ordered_json j;
  j["stun_version"] = STUN_VERSION;
  j["finished"] = utc_now_iso8601();
  j["machine"] = machine_description();
  j["threads"] = thread_count();
  // The BLAS and, for OpenBLAS, the kernel it chose (OPENBLAS_CORETYPE
  // overrides it): another kernel sums in another order, and the student's
  // digits move with it (docs/results/student_uncertainty.md).
  for (const auto& [name, version] : library_versions())
    if (name == "BLAS" || name == "LibTorch") j[name == "BLAS" ? "blas" : "libtorch"] = version;
  j["preset"] = a.preset;
  j["overrides"] = a.overrides;
  j["city_preset"] = a.options.city_preset;
  j["seed"] = a.seed;
  j["pixel_recall@1"] = demo.pixel_recall1;
  nlohmann::ordered_json stages = nlohmann::ordered_json::object();
  for (const auto& [what, s] : times) stages[what] = s;
  j["stage_seconds"] = stages;
  j["total_seconds"] = total_seconds;
  write_text_atomically(a.options.out / "demo.json", json_text(j, 2) + "\n");
}

int run_demo_command(const DemoArgs& a) {
  const auto t_start = Clock::now();
  const DemoOptions o = demo_options(a);
  TerminalProgress bar;
  const DemoResult demo = run_demo(o, print_events(bar), bar.context());
  bar.finish();
  print_demo_result(demo);
  StageTimes times = demo.times;
  std::unique_ptr<QApplication> app;
  if (!a.no_report) app = write_demo_report(demo, o.out, bar, times);
  print_times(times, t_start);
  write_demo_summary(a, demo, times, seconds_since(t_start));
  if (a.no_gui) return 0;
  return open_in_gui(demo.run_path, o.out, std::move(app));
}

}  // namespace

Run define_demo(CLI::App& cmd) {
  describe(
      cmd,
      "The embedded default job: the synthetic city (demo preset: 3,000 database images and\n"
      "1,500 queries per split) -> a teacher trained with the triplet loss -> the STUN student\n"
      "-> the test and validation splits embedded with both into DIR/run.h5 and\n"
      "DIR/val_run.h5 (methods 'teacher' and 'stun') -> the teacher's top-10 verified with\n"
      "local features -> the metrics table, DIR/metrics.json and DIR/demo.json (the run's\n"
      "settings, machine and stage times) -> the report in DIR/report -> the GUI.\n"
      "Re-running reuses what is in DIR: finished stages are skipped, an interrupted\n"
      "training (Ctrl-C) resumes where it stopped.");
  auto a = std::make_shared<DemoArgs>();
  CliOptions options(cmd);
  options.path(OptionDoc("out", "DIR", "output folder"), a->options.out);
  options.text(OptionDoc("preset", "NAME", "training preset", preset_names()), a->preset);
  options.texts(OptionDoc("set", "FIELD=VALUE", "override a preset field (repeatable)"),
                a->overrides);
  options.integer(OptionDoc("seed", "S", "seed of the city and of training"), a->seed);
  options.text(OptionDoc("city-preset", "NAME", "synthetic city preset", synth::preset_names()),
               a->options.city_preset);
  options.flag(OptionDoc("no-report", "", "skip the report"), a->no_report);
  options.flag(OptionDoc("no-gui", "",
                         "do not open the GUI at the end (it opens only when a display exists)"),
               a->no_gui);
  return [a] {
    refuse_distributed_environment("stun demo");
    return run_demo_command(*a);
  };
}

}  // namespace stun::cli
