#pragma once
// Training the STUN student: the teacher frozen supplies mu_T for every
// training image (database and queries, one image at a time in batches);
// the student (same backbone and mean head plus the variance head) starts
// from the teacher's weights and learns to reproduce mu_T, and in doing so
// its variance. Validation recall@1 and ECE_r@1 each epoch; the kept
// checkpoint is the one with the lowest validation ECE (the released
// code's choice) or the highest recall@1.
//
// This header has no torch: the CLI and GUI include it.

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "core/io/place_dataset.h"
#include "core/model/presets.h"
#include "core/train/bad_image.h"
#include "core/util/progress.h"

namespace stun {

struct StudentEpoch {
  int epoch = 0;
  double loss = 0;
  double val_recall1 = 0, val_ece_r1 = 0;
  double sigma_sq_mean = 0, sigma_sq_min = 0, sigma_sq_max = 0;  // over validation queries
  double learning_rate = 0, seconds = 0;
};

struct StudentTrainOptions {
  PlaceDataset train, val;        // with image roots set
  std::filesystem::path teacher;  // teacher checkpoint (ours or a torch.save file)
  Preset preset;
  std::string loss_form = "reference";  // reference | gaussian-nll
  std::string select_by = "ece";        // ece | recall
  bool init_from_teacher = true;        // "fine-tune the prior" (method.md default)
  std::filesystem::path out_dir;        // best.pt, last.pt (+ sidecars), curves.json
  uint64_t seed = 1;
  bool resume = false;
  int64_t max_steps_per_epoch = 0;                    // 0: every image (tests use a few)
  bool skip_bad_images = false;                       // as TeacherTrainOptions::skip_bad_images
  std::function<void(const StudentEpoch&)> on_epoch;  // after each epoch's checkpoints
};

struct StudentTrainResult {
  std::vector<StudentEpoch> epochs;
  std::vector<BadImage> bad_images;  // skipped (skip_bad_images)
  int best_epoch = -1;
  std::filesystem::path best_checkpoint, last_checkpoint;
};

StudentTrainResult train_student(const StudentTrainOptions& options, const JobContext& ctx = {});

}  // namespace stun
