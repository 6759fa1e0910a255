#pragma once
// The one epoch loop every trainer runs (teacher, MC Dropout and BTL through
// train_teacher, the STUN student, PFE). The loop owns what they share:
// resuming from last.pt (a finished epoch or one interrupted mid-way), the
// optimizer and its learning-rate decay, the batches with progress, stop
// checks and the optimizer steps, the curves, the checkpoints after every
// epoch, the save on an interrupt, early stopping and when on_epoch is
// called. A trainer supplies only its epoch: the batches' loss, validation,
// its record and which epoch is best.
//
// Internal to core/train: includes torch/torch.h.

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/train/training_run.h"

namespace stun {

// What the loop tells a trainer about the epoch just trained.
struct EpochTotals {
  int epoch = 0;
  double loss = 0;  // mean batch loss (0 without batches)
  int64_t items = 0;
  double learning_rate = 0;
  double seconds = 0;  // including the time before an interrupt, when resumed
  // This process's part of the epoch: begin_epoch, the batches (loss,
  // backward, optimizer step) and validate.
  double prepare_seconds = 0, steps_seconds = 0, validation_seconds = 0;
};

// How the trainer wants the epoch kept.
struct EpochVerdict {
  EpochVerdict();                  // not noexcept: see below
  nlohmann::ordered_json sidecar;  // the checkpoints' sidecar (settings, state, metrics)
  nlohmann::ordered_json resume;   // extra fields for last.pt only (state --resume needs)
  bool improved = false;           // best.pt becomes this epoch
  bool stop = false;               // early stopping: no further epoch
};

// Declared above and defaulted here, not on its first declaration, so that
// the default constructor is not implicitly noexcept: json's noexcept default
// constructor reaches a JSON_THROW (one a null value never takes), which
// bugprone-exception-escape reports against an implicitly noexcept one.
// Same members, same initial values; only the exception specification differs.
inline EpochVerdict::EpochVerdict() = default;

class EpochTrainer {
 public:
  virtual ~EpochTrainer() = default;
  // Prepares epoch `epoch` and returns its number of items (tuples, images,
  // pairs). `partial` holds the trainer's fields of the record saved when
  // this epoch was interrupted (null for a fresh epoch).
  virtual int64_t begin_epoch(int epoch, const nlohmann::json& partial, const JobContext& ctx) = 0;
  virtual int64_t batch_size() const = 0;
  // The batches from `first` on are about to be trained (start prefetching).
  virtual void start_batches(int64_t /*first*/) {}
  // The loss of the batch of items [b0, b0 + batch_size()); the loop steps
  // the optimizer on it.
  virtual torch::Tensor batch_loss(int64_t b0) = 0;
  // After the last batch.
  virtual void validate(const JobContext& ctx) = 0;
  // Interrupted before batch `b0` (b0 = items: during validation): the
  // trainer's fields of the partial record, restored by begin_epoch.
  virtual nlohmann::ordered_json interrupted(int64_t /*b0*/) { return {}; }
  // The epoch's record: kept in the trainer's result; returns its curve row.
  virtual std::vector<std::pair<std::string, double>> record(const EpochTotals& totals) = 0;
  // Which epoch is kept, after the record is in `curves` (the student saves
  // its candidates here).
  virtual EpochVerdict verdict(const EpochTotals& totals, const EpochCurves& curves) = 0;
  // After the epoch's checkpoints are written: the trainer's on_epoch.
  virtual void epoch_saved() {}
};

// Where EpochLoop::run starts: epoch 0 of a fresh run, or where --resume
// continues.
struct EpochStart {
  EpochStart();              // not noexcept: as EpochVerdict's
  int epoch = 0;             // the first epoch to train
  double learning_rate = 0;  // its learning rate
  EpochCurves curves;        // the epochs before it
  // What last.pt records now: what an interrupt before the first saved
  // epoch writes (when resuming, last.pt's sidecar without "partial").
  nlohmann::ordered_json last_sidecar;
  // The interrupted epoch's record when resuming one (that epoch is then
  // the first, at its saved learning rate); null otherwise.
  nlohmann::json partial;
  bool resuming = false;  // Adam's state is read from beside last.pt
};

inline EpochStart::EpochStart() = default;  // not noexcept: see EpochVerdict

// Where --resume continues: last.pt's net, and the start it gives.
struct ResumePoint {
  LoadedModel last;
  EpochStart start;
};

struct EpochLoopConfig {
  int epochs = 0;
  double lr_decay = 1;
  double weight_decay = 0;
  // The partial record's name for the next batch position ("next_tuple",
  // "next_image"): sidecars stay readable by earlier versions.
  std::string next_key = "next_item";
};

class EpochLoop {
 public:
  EpochLoop(const TrainingRun& run, EpochLoopConfig config);

  // Reads last.pt for --resume; `read_state` reads the trainer's own fields
  // of its sidecar. A missing or damaged field is a StunError naming the
  // sidecar.
  ResumePoint resume(const std::function<void(const nlohmann::json& sidecar)>& read_state) const;

  // Runs epochs [start.epoch, epochs) of `trainer` on `net`; returns the
  // curves of every epoch, those before `start` included.
  EpochCurves run(EpochTrainer& trainer, PlaceNet& net, const ModelInfo& info, EpochStart start,
                  const JobContext& ctx) const;

 private:
  const TrainingRun& run_;
  EpochLoopConfig config_;
};

}  // namespace stun
