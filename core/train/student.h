#pragma once
// Training the STUN student: the teacher frozen supplies mu_T for every
// training image (database and queries, one image at a time in batches);
// the student (same backbone and mean head plus the variance head) learns
// to reproduce mu_T, and in doing so its variance. By default it starts
// where the teacher started (the released code: the ImageNet weights, or
// the teacher's seeded random initialisation), not at the trained teacher,
// where ||mu_S - mu_T|| = 0 and the released loss collapses the variance.
// Validation recall@1, ECE_r@1 and the spread of the uncertainty each
// epoch; the kept checkpoint follows EpochSelector (epoch_selection.h):
// the lowest validation ECE among the epochs within 0.01 of the best
// validation recall@1, or the highest recall@1. A kept student whose
// validation uncertainty is nearly constant (uncertainty_spread below
// kCollapsedSpread) carries a warning in its sidecar.
//
// This header has no torch: the CLI and GUI include it.

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "core/eval/uncertainty.h"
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
  double spread = 0;  // uncertainty_spread of the validation queries' u
  double learning_rate = 0, seconds = 0;
  double seconds_steps = 0, seconds_validation = 0;  // this process's parts of `seconds`
};

struct StudentTrainOptions {
  PlaceDataset train, val;        // with image roots set
  std::filesystem::path teacher;  // teacher checkpoint (ours or a torch.save file)
  Preset preset;
  std::string loss_form = "reference";  // reference | gaussian-nll
  std::string select_by = "ece";        // ece | recall
  double recall_tolerance = 0.01;       // select_by ece: within this of the best recall@1
  // Where the student starts (docs/method.md "Initialisation"):
  //   "initial"          the teacher's initial weights (default): `pretrained`
  //                      when set, else the ImageNet file the teacher's
  //                      sidecar records, else the teacher's seeded random
  //                      initialisation (its sidecar's seed; `seed` for a
  //                      teacher without one);
  //   "trained-teacher"  the trained teacher's weights.
  std::string init = "initial";
  std::filesystem::path pretrained;  // ImageNet weights for init "initial"
  // The variance head's starting point (a sigmoid head; the identity head
  // of gaussian-nll always keeps PyTorch's):
  //   "inside-clamp"  bias logit(0.04), so the released loss's shift
  //                   clamp(10 s + 0.2, 0, 1) starts in its linear range
  //                   and the head trains;
  //   "pytorch"       PyTorch's default Linear initialisation, as the
  //                   released code builds it: s ~ 0.5, where the shift is
  //                   saturated, so the head gets no gradient and sigma^2
  //                   is a fixed random projection of the trained features.
  std::string variance_init = "inside-clamp";
  // An epoch whose validation uncertainty_spread is below this carries the
  // collapse warning (uncertainty.h documents the measure and the default).
  double collapse_spread = kCollapsedSpread;
  std::filesystem::path out_dir;  // best.pt, last.pt (+ sidecars), curves.json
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
  std::string init;     // where the weights started, in words
  std::string warning;  // the kept epoch's collapse warning (empty: none)
  std::filesystem::path best_checkpoint, last_checkpoint;
};

// The collapse warning for a validation spread (empty when the spread is at
// or above `threshold`).
std::string collapse_warning(double spread, double threshold = kCollapsedSpread);

StudentTrainResult train_student(const StudentTrainOptions& options, const JobContext& ctx = {});

}  // namespace stun
