#pragma once
// What the teacher, student and baseline trainers share: the output folder,
// per-epoch curves, the learning-rate schedule, and the checkpoints written
// after every epoch (best.pt when improved, last.pt + optimizer state, and
// curves.json) or when interrupted mid-epoch (last.pt with a "partial"
// record, so --resume continues at the next batch).
//
// Internal to core/train: includes torch/torch.h.

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/io/place_dataset.h"
#include "core/train/bad_image.h"
#include "core/train/model_file.h"
#include "core/util/progress.h"

namespace stun {

// Named per-epoch series of equal length, in insertion order; stored in
// checkpoint sidecars, curves.json and the run file's /training group.
class EpochCurves {
 public:
  // Appends one epoch; the first call fixes the series names and order. A
  // series new to curves resumed from an earlier version's run gets NaN for
  // the epochs before it.
  void add(const std::vector<std::pair<std::string, double>>& row);
  size_t size() const { return rows_; }
  const std::vector<std::pair<std::string, std::vector<double>>>& series() const { return series_; }
  // Value of `name` at epoch row `i`; throws StunError when absent.
  double at(const std::string& name, size_t i) const;
  // The same, or `fallback` when there is no such series (or row).
  double at_or(const std::string& name, size_t i, double fallback) const;

  nlohmann::ordered_json to_json() const;
  // Throws StunError naming `what` when `j` is not an object of equal-length
  // numeric arrays.
  static EpochCurves from_json(const nlohmann::ordered_json& j, const std::string& what);

 private:
  std::vector<std::pair<std::string, std::vector<double>>> series_;
  size_t rows_ = 0;
};

// The output folder of a training run, created if needed.
class TrainingRun {
 public:
  // `what` names the command in errors ("train-teacher").
  TrainingRun(const std::filesystem::path& out_dir, const std::string& what);

  std::filesystem::path best() const { return dir_ / "best.pt"; }
  std::filesystem::path last() const { return dir_ / "last.pt"; }
  std::filesystem::path optimizer_file() const { return dir_ / "last.pt.optim"; }

  // The net and sidecar of last.pt for --resume; throws StunError when there
  // is nothing to resume.
  LoadedModel load_last() const;
  // Restores Adam's state saved beside last.pt, when present.
  void load_optimizer(torch::optim::Adam& optimizer) const;

  // End of an epoch: best.pt when `improved`, then the optimizer state,
  // last.pt (with `resume_extra` merged into its sidecar) and curves.json.
  void save_epoch(PlaceNet& net, const ModelInfo& info, torch::optim::Adam& optimizer,
                  const nlohmann::ordered_json& extra, const nlohmann::ordered_json& resume_extra,
                  bool improved, const EpochCurves& curves) const;

  // A kept candidate epoch's checkpoint (the student's epoch selection):
  // DIR/candidates/epoch_NNN.pt (1-based NNN), its sidecar beside it.
  std::filesystem::path candidate(int epoch) const;
  void save_candidate(PlaceNet& net, const ModelInfo& info, int epoch,
                      const nlohmann::ordered_json& sidecar) const;
  // best.pt (and its sidecar) becomes a copy of candidate `epoch`'s, atomically.
  void promote_candidate(int epoch) const;
  // Removes candidate `epoch`'s files (and the folder once it is empty).
  void drop_candidate(int epoch) const;

  // A data-parallel job's communication per epoch (World::costs over each
  // epoch's steps): DIR/distributed.json, this run's epochs (a resumed
  // run's from where it resumed).
  void save_job_costs(const nlohmann::ordered_json& costs) const;

  // Whether this process writes the run's files: in a data-parallel job
  // only rank 0 does (the others' saves do nothing).
  static bool writes();
  // `sidecar` with the job it was trained in: "world_size" and
  // "dist_backend" ("none" for one process).
  static nlohmann::ordered_json with_job(nlohmann::ordered_json sidecar);

  // Mid-epoch (interrupted): last.pt and the optimizer state with
  // sidecar["partial"] = `partial`; best.pt and curves.json are untouched.
  void save_partial(PlaceNet& net, const ModelInfo& info, torch::optim::Adam& optimizer,
                    nlohmann::ordered_json sidecar, const nlohmann::ordered_json& partial) const;

 private:
  std::filesystem::path dir_;
  std::string what_;
};

// Replaces every parameter and buffer of `net` except its variance head
// with `source`'s (same architecture; `what` names the source in errors).
// The variance head keeps its own values.
void assign_all_but_variance_head(PlaceNet& net, PlaceNet& source, const std::string& what);

// Loads `pretrained` (a torchvision state_dict, a torch.save file in the
// STUN layout or one of our checkpoints) into `net`, all but the variance
// head. Throws StunError naming the file when it is not a trainable net of
// `net`'s architecture.
void load_pretrained(PlaceNet& net, const std::filesystem::path& pretrained, int input_size);

// The weights a training run starts from: the net of `options` built right
// after torch::manual_seed(seed) (PyTorch-style random initialisation), with
// `pretrained`'s weights loaded when that is not empty. The teacher's
// trainer starts here; the STUN student by default starts where its teacher
// started (docs/method.md "Initialisation").
PlaceNet initial_net(const PlaceNetOptions& options, uint64_t seed,
                     const std::filesystem::path& pretrained, int input_size);

// Sets the learning rate of every parameter group.
void set_learning_rate(torch::optim::Adam& optimizer, double lr);

// A loss value for a progress line: 4 significant digits.
std::string format_loss(double loss);

// Throws StunError when a split cannot be trained on: no database images,
// no queries, or names and positions that disagree. `role` is "training"
// or "validation".
void check_training_split(const PlaceDataset& split, const std::string& role);

// Decodes every database image and query of `split` (in parallel) and
// returns the ones that fail, database first. With `drop` they are removed
// from the split together with their positions.
std::vector<BadImage> check_split_images(PlaceDataset& split, bool drop, const std::string& stage,
                                         const JobContext& ctx = {});

// Handles bad images the way the user chose: throws StunError listing them
// (with the count and the option that skips them) unless `skip`, in which
// case they are dropped and listed in `out_dir/bad_images.txt`. Returns
// the dropped images.
std::vector<BadImage> handle_bad_images(PlaceDataset& train, PlaceDataset& val, bool skip,
                                        const std::filesystem::path& out_dir,
                                        const JobContext& ctx = {});

}  // namespace stun
