#pragma once
// Training a teacher (contrastive, triplet or quadruplet loss) with the
// NetVLAD-style mining of docs/method.md "Tuple mining": per epoch the
// embedding cache is refreshed, tuples mined, Adam steps taken over shuffled
// batches of tuples, the learning rate decayed, and validation recall@1
// measured; the best checkpoint is kept and training stops early after
// `patience` epochs without a better recall@1 (docs/method.md
// "Optimisation"). Every epoch ends with a resumable checkpoint.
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

struct EpochRecord {
  int epoch = 0;
  double loss = 0;  // mean training loss over the epoch's batches
  double val_recall1 = 0;
  int64_t tuples = 0, skipped = 0;
  double learning_rate = 0;
  double seconds = 0;
  // Where the epoch's time went (this process's share of an epoch resumed
  // mid-way): the cache refresh (embedding the training database and
  // queries), mining, the network steps (forward, loss, backward, Adam),
  // the part of those steps spent waiting for the next batch's images to
  // decode, and validation.
  double seconds_cache = 0, seconds_mining = 0, seconds_steps = 0, seconds_decode_wait = 0,
         seconds_validation = 0;
};

// How BTL's variance head starts, as its sidecar and an experiment's stage
// settings record it: zero weights and v = 1e-3 for every image, as the
// released BTL baseline starts.
inline constexpr const char* kBtlVarianceInit = "zero-weights-v1e-3";

struct TeacherTrainOptions {
  PlaceDataset train, val;  // with image roots set
  Preset preset;
  std::string loss = "triplet";  // contrastive | triplet | quadruplet
  // What is trained with this mining and loop (docs/method.md "Baselines"):
  //   "teacher"    the plain teacher (kind teacher), loss as above;
  //   "mc_dropout" the teacher with dropout `dropout_p` after every
  //                convolution, active in training and at test time;
  //   "btl"        mean head + a 1-D variance head (softplus), trained with
  //                the Bayesian triplet loss (`loss` is ignored; mining uses
  //                the triplet margin); kind btl. Its variance head starts
  //                as kBtlVarianceInit says.
  std::string method = "teacher";
  double dropout_p = 0.2;            // for mc_dropout
  std::filesystem::path out_dir;     // best.pt, last.pt (+ .json sidecars), curves.json
  std::filesystem::path pretrained;  // optional torchvision/STUN torch.save file
  uint64_t seed = 1;
  bool resume = false;              // continue from out_dir/last.pt
  int64_t max_steps_per_epoch = 0;  // 0: all tuples (tests use a few)
  // Missing or undecodable images: false stops with their list before
  // training; true trains without them (listed in out_dir/bad_images.txt).
  bool skip_bad_images = false;
  // Called after every epoch's checkpoints are written (for live tables).
  std::function<void(const EpochRecord&)> on_epoch;
};

struct TeacherTrainResult {
  std::vector<EpochRecord> epochs;
  std::vector<BadImage> bad_images;  // skipped (skip_bad_images)
  int best_epoch = -1;
  double best_recall1 = -1;
  bool stopped_early = false;
  std::filesystem::path best_checkpoint, last_checkpoint;
};

TeacherTrainResult train_teacher(const TeacherTrainOptions& options, const JobContext& ctx = {});

}  // namespace stun
