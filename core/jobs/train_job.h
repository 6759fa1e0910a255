#pragma once
// Training from the GUI with the same core jobs as the CLI: a teacher, the
// baselines trained with its loop (MC Dropout, BTL), a STUN student or a
// PFE head from a trained teacher, reporting the curves after every epoch
// so the Training view draws them live. Cancel stops after the current
// step with last.pt intact; `resume` continues from it. Torch-free header:
// the LibTorch code stays in train_job.cpp.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "core/io/run_file.h"
#include "core/util/progress.h"

namespace stun {

struct TrainRequest {
  // teacher | student | mc_dropout | btl | pfe (trainable_methods()).
  std::string method = "teacher";
  std::filesystem::path data;  // dataset folder: structure/*_{train,val}.mat, database/, queries/
  std::filesystem::path out_dir;    // best.pt, last.pt, curves.json
  std::string preset = "tiny";      // core/model/presets.h
  std::string loss = "triplet";     // teacher: contrastive | triplet | quadruplet
  int epochs = 0;                   // 0: the preset's (the student's for student and pfe)
  int64_t max_steps_per_epoch = 0;  // 0: all tuples (images for student and pfe)
  std::filesystem::path teacher;    // student and pfe: the trained teacher's checkpoint
  bool resume = false;              // continue from out_dir/last.pt
};

// The methods a TrainRequest can train, in menu order.
const std::vector<std::string>& trainable_methods();
// The run-file kind of what `method` trains (student: "stun").
std::string trained_kind(const std::string& method);

// Trains; `on_epoch` (called on the worker thread) gets the curves so far,
// named "<out folder name>": epoch, loss and learning rate, then
//   teacher, mc_dropout, btl: "val recall@1";
//   student: "recall@1", "ece_recall@1" (validation), "sigma_sq_mean";
//   pfe: "val loss" (-MLS per pair), "sigma_sq_mean".
// Returns the best checkpoint. Throws StunError naming the file at fault,
// or the request's problem (an unknown method, a student without teacher).
std::filesystem::path train_job(const TrainRequest& request,
                                const std::function<void(const TrainingCurves&)>& on_epoch,
                                const JobContext& ctx = {});

}  // namespace stun
