#pragma once
// Training a teacher from the GUI (the same core job as `stun
// train-teacher`), reporting the curves after every epoch so the Training
// view draws them live. Torch-free header: the LibTorch code stays in
// train_job.cpp.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

#include "core/io/run_file.h"
#include "core/util/progress.h"

namespace stun {

struct TrainRequest {
  std::filesystem::path data;  // dataset folder: structure/*_{train,val}.mat, database/, queries/
  std::filesystem::path out_dir;    // best.pt, last.pt, curves.json
  std::string preset = "tiny";      // core/model/presets.h
  std::string loss = "triplet";     // contrastive | triplet | quadruplet
  int epochs = 0;                   // 0: the preset's
  int64_t max_steps_per_epoch = 0;  // 0: all tuples
};

// Trains; `on_epoch` (called on the worker thread) gets the curves so far,
// named "<out folder name>": epoch, loss, val recall@1, learning rate.
// Returns the best checkpoint. Throws StunError naming the file at fault.
std::filesystem::path train_teacher_job(const TrainRequest& request,
                                        const std::function<void(const TrainingCurves&)>& on_epoch,
                                        const JobContext& ctx = {});

}  // namespace stun
