#pragma once
// The demo pipeline as one job, for `stun demo` and the GUI's "Run the demo"
// button: the synthetic city -> a teacher trained with the triplet loss ->
// the STUN student -> the test and validation splits embedded with both
// into OUT/run.h5 and OUT/val_run.h5 -> the teacher's top-10 verified with
// local features on both (core/jobs/verify_job.h) -> the test split's
// evaluation and OUT/metrics.json. Every stage reuses what an earlier
// run left in OUT: a finished stage with the same settings is skipped (one
// with other settings is an error naming its folder), an interrupted
// training resumes. The report is the caller's (it needs Qt).
//
// Torch-free and Qt-free header.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "core/io/run_file.h"
#include "core/jobs/evaluate_run.h"
#include "core/model/presets.h"
#include "core/train/student.h"
#include "core/train/teacher.h"
#include "core/util/progress.h"
#include "core/verify/local_features.h"

namespace stun {

inline FeatureOptions demo_verify_features() {
  FeatureOptions f;
  f.kind = FeatureKind::Orb;
  f.upscale = 2.0;
  return f;
}
inline MatchOptions demo_verify_matching() {
  MatchOptions m;
  m.model = GeometricModel::Homography;
  return m;
}

struct DemoOptions {
  std::filesystem::path out = "stun-demo";
  std::string city_preset = "demo";  // synthetic city preset: demo, tiny or pitts30k
  Preset preset = preset_by_name("cpu");
  uint64_t seed = 1;
  // The teacher's verification (stage 5): ORB at twice the city's 128 x 96
  // and a homography, chosen on the validation split among SIFT and ORB at
  // 1x-3x with either model (docs/results/verification_settings.md).
  FeatureOptions verify_features = demo_verify_features();
  MatchOptions verify_matching = demo_verify_matching();
};

// What the pipeline tells its caller as it goes, on the job's thread. Every
// member is optional.
struct DemoEvents {
  // Stage `n` of `total` begins.
  std::function<void(int n, int total, const std::string& what)> stage;
  // A line worth showing: what is reused or resumed, the city's splits, the
  // student's start.
  std::function<void(const std::string& line)> note;
  std::function<void(const EpochRecord&)> teacher_epoch;
  std::function<void(const StudentEpoch&)> student_epoch;
};

struct DemoResult {
  std::filesystem::path run_path;  // OUT/run.h5
  RunFile run;
  // The validation split embedded by the same models (OUT/val_run.h5): the
  // calibration run of the accept thresholds (`stun decide`, the report).
  std::filesystem::path calibration_path;
  RunFile calibration;
  EvaluatedRun evaluated;
  double pixel_recall1 = -1;  // the city's raw-pixel baseline on the test split (-1: unknown)
  // Seconds per stage, in order: synthetic city, teacher, student,
  // embedding, verification + metrics.
  std::vector<std::pair<std::string, double>> times;
};

// The number of stages run_demo() reports; the caller's report is one more.
inline constexpr int kDemoStages = 5;

// Runs the pipeline. Throws StunError naming the file or folder at fault,
// Cancelled when ctx.stop says so (a training stage saves last.pt first).
DemoResult run_demo(const DemoOptions& options, const DemoEvents& events = {},
                    const JobContext& ctx = {});

}  // namespace stun
