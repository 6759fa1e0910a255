#include "core/jobs/demo.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <system_error>

#include <nlohmann/json.hpp>

#include "core/io/dataset_folder.h"
#include "core/io/metrics_json.h"
#include "core/io/run_file_rows.h"
#include "core/jobs/derived_methods.h"
#include "core/jobs/stage_dir.h"
#include "core/jobs/verify_job.h"
#include "core/synth/synth_job.h"
#include "core/train/embed.h"
#include "core/util/atomic_file.h"
#include "core/util/clock.h"
#include "core/util/error.h"

namespace stun {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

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

struct Pipeline {
  Pipeline(const DemoOptions& options, const DemoEvents& e, const JobContext& c)
      : o(options), events(e), ctx(c) {}
  const DemoOptions& o;
  const DemoEvents& events;
  const JobContext& ctx;
  fs::path city = o.out / "city", teacher_dir = o.out / "teacher", student_dir = o.out / "student";
  DemoResult result;
  bool trained = false;

  void stage(int n, const std::string& what) const {
    if (events.stage) events.stage(n, kDemoStages + 1, what);
  }
  void note(const std::string& line) const {
    if (events.note) events.note(line);
  }

  void make_city() {
    stage(1, "synthetic city (" + o.city_preset + " preset) -> " + city.string());
    const auto t0 = Clock::now();
    if (fs::exists(city / "manifest.json")) {
      check_city(city, o.city_preset, o.seed);
      note("reusing " + city.string());
    } else {
      synth::SynthOptions so;
      so.out = city;
      so.preset = o.city_preset;
      so.seed = o.seed;
      const synth::SynthSummary s = synth::run_synth(so, ctx);
      for (const auto& sp : s.splits) {
        char line[160];
        std::snprintf(
            line, sizeof line, "  %-5s %5lld database, %5lld queries, raw-pixel recall@1 %.3f",
            sp.name.c_str(), (long long)sp.num_db, (long long)sp.num_queries, sp.pixel_recall1);
        note(line);
      }
    }
    result.times.emplace_back("synthetic city", seconds_since(t0));
  }

  void train_teacher_stage(const PlaceDataset& train, const PlaceDataset& val) {
    stage(2, "teacher (" + o.preset.backbone + ", triplet loss, preset " + o.preset.name + ") -> " +
                 teacher_dir.string());
    const auto t0 = Clock::now();
    const StageDir teacher_stage(teacher_dir, {{"method", "teacher"},
                                               {"loss", "triplet"},
                                               {"preset", to_json(o.preset)},
                                               {"seed", o.seed}});
    if (teacher_stage.finished()) {
      note("reusing " + (teacher_dir / "best.pt").string());
    } else {
      TeacherTrainOptions t;
      t.train = train;
      t.val = val;
      t.preset = o.preset;
      t.loss = "triplet";
      t.out_dir = teacher_dir;
      t.seed = o.seed;
      t.resume = teacher_stage.resumable();
      if (t.resume) note("resuming from " + (teacher_dir / "last.pt").string());
      t.on_epoch = events.teacher_epoch;
      const TeacherTrainResult r = train_teacher(t, ctx);
      teacher_stage.mark_finished(
          r.best_checkpoint, seconds_since(t0),
          {{"best_epoch", r.best_epoch}, {"best_val_recall@1", r.best_recall1}});
      trained = true;
    }
    result.times.emplace_back("teacher", seconds_since(t0));
  }

  void train_student_stage(const PlaceDataset& train, const PlaceDataset& val) {
    stage(3, "STUN student (variance head, reference loss) -> " + student_dir.string());
    const auto t0 = Clock::now();
    const StudentTrainOptions defaults;
    const StageDir student_stage(student_dir,
                                 {{"method", "stun"},
                                  {"teacher", fs::absolute(teacher_dir / "best.pt").string()},
                                  {"init", defaults.init},
                                  {"student_loss", defaults.loss_form},
                                  {"select_by", defaults.select_by},
                                  {"recall_tolerance", defaults.recall_tolerance},
                                  {"preset", to_json(o.preset)},
                                  {"seed", o.seed}});
    if (student_stage.finished()) {
      note("reusing " + (student_dir / "best.pt").string());
    } else {
      StudentTrainOptions s;
      s.train = train;
      s.val = val;
      s.teacher = teacher_dir / "best.pt";
      s.preset = o.preset;
      s.out_dir = student_dir;
      s.seed = o.seed;
      s.resume = student_stage.resumable();
      if (s.resume) note("resuming from " + (student_dir / "last.pt").string());
      s.on_epoch = events.student_epoch;
      const StudentTrainResult r = train_student(s, ctx);
      note("  started from " + r.init + "; kept epoch " + std::to_string(r.best_epoch + 1));
      if (!r.warning.empty()) note("  warning: " + r.warning);
      student_stage.mark_finished(r.best_checkpoint, seconds_since(t0),
                                  {{"best_epoch", r.best_epoch}});
      trained = true;
    }
    result.times.emplace_back("student", seconds_since(t0));
  }

  // A split embedded with both models into `path`, or the file an earlier
  // run left when nothing was trained since.
  RunFile embed_split(const PlaceDataset& split, const fs::path& path) {
    if (!trained && fs::exists(path)) {
      note("reusing " + path.string());
      return read_run_file(path);
    }
    RunFile run = embed_run(
        split, {{"teacher", teacher_dir / "best.pt"}, {"stun", student_dir / "best.pt"}}, {}, ctx);
    // The report drawn from this run says when it was made, as the file does.
    run.created = utc_now_iso8601();
    write_run_file(path, run);
    return run;
  }

  void embed_splits(const PlaceDataset& test, const PlaceDataset& val) {
    result.run_path = o.out / "run.h5";
    result.calibration_path = o.out / "val_run.h5";
    stage(4, "test and validation splits embedded with both -> " + result.run_path.string() + ", " +
                 result.calibration_path.string());
    const auto t0 = Clock::now();
    result.run = embed_split(test, result.run_path);
    result.calibration = embed_split(val, result.calibration_path);
    result.times.emplace_back("embedding", seconds_since(t0));
  }

  // The teacher's top-10 verified on both runs; a run that holds a
  // verification with these settings keeps it.
  void verify_teacher() {
    VerifyOptions vo;
    vo.method = "teacher";
    vo.features = o.verify_features;
    vo.matching = o.verify_matching;
    stage(5, "geometric verification of the teacher's top-" + std::to_string(vo.k) + " (" +
                 vo.features.describe() + "; " + to_string(vo.matching.model) + ") on both runs");
    const auto t0 = Clock::now();
    for (auto [run, path] : {std::pair{&result.run, &result.run_path},
                             {&result.calibration, &result.calibration_path}}) {
      const VerificationRecord* v = run->find_verification("teacher");
      if (v && v->features == vo.features.describe() && v->matching == vo.matching.describe() &&
          v->inliers.cols == vo.k) {
        note("reusing the verification in " + path->string());
        continue;
      }
      const VerifyResult r = verify_run(*run, *path, vo, ctx);
      store_verification(*path, r.record, ctx);
      auto& list = run->verification;
      list.erase(std::remove_if(list.begin(), list.end(),
                                [](const VerificationRecord& x) { return x.method == "teacher"; }),
                 list.end());
      list.push_back(r.record);
      for (const std::string& n : r.notes) note("  warning: " + n);
      for (const std::string& line : r.summary())
        note("  " + path->filename().string() + ": " + line);
    }
    // The teacher's training-free and geometric uncertainties beside STUN's.
    add_derived_methods(result.run, {});
    add_derived_methods(result.calibration, {});
    result.evaluated = evaluate_run(result.run, {}, ctx);
    write_metrics_json(o.out / "metrics.json", result.evaluated.to_json());
    result.times.emplace_back("verification + metrics", seconds_since(t0));
    result.pixel_recall1 = pixel_recall1(city);
  }
};

}  // namespace

DemoResult run_demo(const DemoOptions& options, const DemoEvents& events, const JobContext& ctx) {
  std::error_code ec;
  fs::create_directories(options.out, ec);
  if (ec) throw StunError(options.out.string() + ": cannot create folder: " + ec.message());
  Pipeline p(options, events, ctx);
  p.make_city();
  auto split = [&](const char* name) {
    return read_dataset_split(find_structure_file(p.city, name));
  };
  const PlaceDataset train = split("train"), val = split("val"), test = split("test");
  p.train_teacher_stage(train, val);
  p.train_student_stage(train, val);
  p.embed_splits(test, val);
  p.verify_teacher();
  return std::move(p.result);
}

}  // namespace stun
