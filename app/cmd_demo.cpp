// stun demo: the embedded default job. Synthetic city (demo preset) ->
// teacher (triplet) -> STUN student -> embed the test split with both into
// DIR/run.h5 -> metrics table -> report -> GUI (when a display exists). Every stage reuses what a
// previous run left in DIR: a finished stage is skipped, an interrupted
// training is resumed.

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>

#include "app/args.h"
#include "app/commands.h"
#include "app/dataset_args.h"
#include "app/print_metrics.h"
#include "app/qt_app.h"
#include "app/terminal.h"
#include "core/io/run_file.h"
#include "core/jobs/evaluate_run.h"
#include "core/jobs/stage_dir.h"
#include "core/synth/synth_job.h"
#include "core/train/embed.h"
#include "core/train/student.h"
#include "core/train/teacher.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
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

void stage(int n, const std::string& what) {
  std::cout << "\n[" << n << "/5] " << what << "\n" << std::flush;
}

// The city in `city` was generated with `preset` and `seed`; another one is
// an error naming the folder (reusing it would train on other data).
void check_city(const fs::path& city, const std::string& preset, uint64_t seed) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(read_text_file(city / "manifest.json"));
  } catch (const nlohmann::json::exception& e) {
    throw StunError((city / "manifest.json").string() + ": damaged (" + e.what() + ")");
  }
  const std::string had_preset = j.value("preset", std::string("?"));
  const uint64_t had_seed = j.value("seed", uint64_t(0));
  if (had_preset != preset || had_seed != seed) {
    throw StunError(city.string() + " holds the '" + had_preset + "' city of seed " +
                    std::to_string(had_seed) + ", not the '" + preset + "' city of seed " +
                    std::to_string(seed) + "; use another --out or delete the folder");
  }
}

// The raw-pixel baseline of the test split, as the synthetic city's manifest
// records it (negative when absent).
double pixel_recall1(const fs::path& city) {
  try {
    std::ifstream in(city / "manifest.json");
    const auto j = nlohmann::json::parse(in);
    return j.at("splits").at("test").at("pixel_baseline_recall@1").get<double>();
  } catch (const std::exception&) {
    return -1;
  }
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
  const fs::path out = a.get_or("out", "stun-demo");
  const uint64_t seed = uint64_t(a.get_int("seed", 1));
  const Preset preset = preset_from_args(a, "cpu");
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) throw StunError(out.string() + ": cannot create folder: " + ec.message());
  const fs::path city = out / "city", teacher_dir = out / "teacher", student_dir = out / "student";
  const fs::path run_path = out / "run.h5";
  TerminalProgress bar;
  std::vector<std::pair<std::string, double>> times;
  bool trained = false;

  // 1. The synthetic city.
  const std::string city_preset = a.get_or("city-preset", "demo");
  stage(1, "synthetic city (" + city_preset + " preset) -> " + city.string());
  auto t0 = Clock::now();
  if (fs::exists(city / "manifest.json")) {
    check_city(city, city_preset, seed);
    std::cout << "reusing " << city.string() << "\n";
  } else {
    synth::SynthOptions so;
    so.out = city;
    so.preset = city_preset;
    so.seed = seed;
    const synth::SynthSummary s = synth::run_synth(so, bar.context());
    bar.finish();
    for (const auto& sp : s.splits) {
      std::printf("  %-5s %5lld database, %5lld queries, raw-pixel recall@1 %.3f\n",
                  sp.name.c_str(), (long long)sp.num_db, (long long)sp.num_queries,
                  sp.pixel_recall1);
    }
  }
  times.push_back({"synthetic city", seconds_since(t0)});
  PlaceDataset train = split_from(city, "train", a), val = split_from(city, "val", a);
  PlaceDataset test = split_from(city, "test", a);

  // 2. Teacher.
  stage(2, "teacher (" + preset.backbone + ", triplet loss, preset " + preset.name + ") -> " +
               teacher_dir.string());
  t0 = Clock::now();
  const StageDir teacher_stage(
      teacher_dir,
      {{"method", "teacher"}, {"loss", "triplet"}, {"preset", to_json(preset)}, {"seed", seed}});
  if (teacher_stage.finished()) {
    std::cout << "reusing " << (teacher_dir / "best.pt").string() << "\n";
  } else {
    TeacherTrainOptions o;
    o.train = train;
    o.val = val;
    o.preset = preset;
    o.loss = "triplet";
    o.out_dir = teacher_dir;
    o.seed = seed;
    o.resume = teacher_stage.resumable();
    if (o.resume) std::cout << "resuming from " << (teacher_dir / "last.pt").string() << "\n";
    o.on_epoch = [&](const EpochRecord& e) {
      bar.finish();
      std::printf("  epoch %2d: loss %.4f, validation recall@1 %.3f, %lld tuples, %.0f s\n",
                  e.epoch + 1, e.loss, e.val_recall1, (long long)e.tuples, e.seconds);
      std::fflush(stdout);
    };
    const TeacherTrainResult r = train_teacher(o, bar.context());
    bar.finish();
    teacher_stage.mark_finished(
        r.best_checkpoint, seconds_since(t0),
        {{"best_epoch", r.best_epoch}, {"best_val_recall@1", r.best_recall1}});
    trained = true;
  }
  times.push_back({"teacher", seconds_since(t0)});

  // 3. Student.
  stage(3, "STUN student (variance head, reference loss) -> " + student_dir.string());
  t0 = Clock::now();
  const StudentTrainOptions student_defaults;
  const StageDir student_stage(student_dir,
                               {{"method", "stun"},
                                {"teacher", fs::absolute(teacher_dir / "best.pt").string()},
                                {"init", student_defaults.init},
                                {"student_loss", student_defaults.loss_form},
                                {"select_by", student_defaults.select_by},
                                {"recall_tolerance", student_defaults.recall_tolerance},
                                {"preset", to_json(preset)},
                                {"seed", seed}});
  if (student_stage.finished()) {
    std::cout << "reusing " << (student_dir / "best.pt").string() << "\n";
  } else {
    StudentTrainOptions o;
    o.train = train;
    o.val = val;
    o.teacher = teacher_dir / "best.pt";
    o.preset = preset;
    o.out_dir = student_dir;
    o.seed = seed;
    o.resume = student_stage.resumable();
    if (o.resume) std::cout << "resuming from " << (student_dir / "last.pt").string() << "\n";
    o.on_epoch = [&](const StudentEpoch& e) {
      bar.finish();
      std::printf(
          "  epoch %2d: loss %.4f, validation recall@1 %.3f, ECE_r@1 %.3f, spread %.2g, %.0f s\n",
          e.epoch + 1, e.loss, e.val_recall1, e.val_ece_r1, e.spread, e.seconds);
      std::fflush(stdout);
    };
    const StudentTrainResult r = train_student(o, bar.context());
    bar.finish();
    std::cout << "  started from " << r.init << "; kept epoch " << r.best_epoch + 1 << "\n";
    if (!r.warning.empty()) std::cout << "  warning: " << r.warning << "\n";
    student_stage.mark_finished(r.best_checkpoint, seconds_since(t0),
                                {{"best_epoch", r.best_epoch}});
    trained = true;
  }
  times.push_back({"student", seconds_since(t0)});

  // 4. Embedding the test split, metrics.
  stage(4, "test split embedded with both -> " + run_path.string());
  t0 = Clock::now();
  RunFile run;
  if (!trained && fs::exists(run_path)) {
    std::cout << "reusing " << run_path.string() << "\n";
    run = read_run_file(run_path);
  } else {
    run = embed_run(test, {{"teacher", teacher_dir / "best.pt"}, {"stun", student_dir / "best.pt"}},
                    {}, bar.context());
    write_run_file(run_path, run);
    bar.finish();
  }
  const EvaluatedRun result = evaluate_run(run, {}, bar.context());
  bar.finish();
  write_metrics_json(out / "metrics.json", result.to_json());
  times.push_back({"embedding + metrics", seconds_since(t0)});
  std::cout << "\n";
  print_evaluation(std::cout, result);
  const double pixel = pixel_recall1(city);
  const MethodEvaluation* teacher = nullptr;
  const MethodEvaluation* stun = nullptr;
  for (const auto& [name, m] : result.methods) (name == "teacher" ? teacher : stun) = &m;
  if (teacher && stun) {
    const double rt = teacher->recall.at(1), rs = stun->recall.at(1);
    std::printf(
        "\nrecall@1 on the test split: raw pixels %.3f, teacher %.3f (%+.3f), STUN %.3f "
        "(%+.3f against the teacher)\n",
        pixel, rt, rt - pixel, rs, rs - rt);
    if (const auto* c = stun->calibration.find({MetricSpec::Kind::Recall, 1}))
      std::printf("STUN ECE_r@1 %.3f\n", c->ece);
  }
  for (const MethodRecord& m : run.methods) {
    if (!m.warning.empty()) std::printf("warning: %s: %s\n", m.name.c_str(), m.warning.c_str());
  }

  // 5. Report and GUI.
  std::unique_ptr<QApplication> app;
  if (!a.has("no-report")) {
    stage(5, "report -> " + (out / "report/index.html").string());
    t0 = Clock::now();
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
