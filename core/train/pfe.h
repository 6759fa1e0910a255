#pragma once
// Training PFE (Probabilistic Face Embeddings, Shi and Jain 2019) as the
// STUN paper's baseline: the trained teacher is frozen and only a variance
// head (Linear D -> D, softplus: sigma^2 itself) is trained, with the loss
// -MLS(query, positive) over every training query and each of its
// database images within sqrt(nonTrivPosDistSqThr). The frozen backbone's
// GeM features of every training and validation image are computed once;
// the epochs then run on those features (seconds). The kept checkpoint is
// the epoch with the lowest validation loss.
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

struct PfeEpoch {
  int epoch = 0;
  double loss = 0, val_loss = 0;  // -MLS per pair
  double sigma_sq_mean = 0;       // over validation queries
  double learning_rate = 0, seconds = 0;
};

struct PfeTrainOptions {
  PlaceDataset train, val;        // with image roots set
  std::filesystem::path teacher;  // the frozen teacher (ours or a torch.save file)
  Preset preset;  // student_epochs, student_learning_rate, student_batch_size (pairs)
  std::filesystem::path out_dir;  // best.pt, last.pt (+ sidecars), curves.json
  uint64_t seed = 1;
  bool resume = false;  // continue after the last finished epoch (an epoch takes seconds)
  int64_t max_steps_per_epoch = 0;
  bool skip_bad_images = false;
  std::function<void(const PfeEpoch&)> on_epoch;
};

struct PfeTrainResult {
  std::vector<PfeEpoch> epochs;
  std::vector<BadImage> bad_images;
  int best_epoch = -1;
  std::filesystem::path best_checkpoint, last_checkpoint;
};

PfeTrainResult train_pfe(const PfeTrainOptions& options, const JobContext& ctx = {});

}  // namespace stun
