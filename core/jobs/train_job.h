#pragma once
// Training with the same core jobs from the CLI (`stun train-teacher`,
// `train-student`, `train-baseline`) and the GUI (File > Train): a teacher,
// the baselines trained with its loop (MC Dropout, BTL), a STUN student or a
// PFE head from a trained teacher. Every setting is a TrainRequest field
// whose option (name, help, default, range) is described once by
// describe_train_request(); the CLI parses into it, the GUI's dialog takes
// its defaults and choices from it. Cancel stops after the current step with
// last.pt intact; `resume` continues from it. Torch-free header: the
// LibTorch code stays in train_job.cpp.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "core/dist/dist_config.h"
#include "core/io/run_file.h"
#include "core/train/pfe.h"
#include "core/train/student.h"
#include "core/train/teacher.h"
#include "core/util/options.h"
#include "core/util/progress.h"

namespace stun {

struct TrainRequest {
  // teacher | student | mc_dropout | btl | pfe (trainable_methods()); the
  // CLI's spelling mc-dropout is accepted.
  std::string method = "teacher";
  // A dataset folder (structure/*_{train,val}.mat, database/, queries/) or
  // a folder with the structure files.
  std::filesystem::path data;
  std::filesystem::path db_root, q_root;  // image roots; empty: the dataset's own
  std::filesystem::path out_dir;          // best.pt, last.pt, curves.json
  std::string preset = "cpu";             // core/model/presets.h
  std::vector<std::string> overrides;     // FIELD=VALUE applied to the preset
  int64_t epochs = 0;                     // 0: the preset's (the student's for student and pfe)
  int64_t max_steps_per_epoch = 0;        // 0: all tuples (images for student and pfe)
  int64_t seed = 1;
  bool resume = false;           // continue from out_dir/last.pt
  bool skip_bad_images = false;  // train without missing or undecodable images
  // teacher, mc_dropout: contrastive | triplet | quadruplet (btl has its own).
  std::string loss = "triplet";
  // student and pfe: the trained teacher's checkpoint to learn from;
  // mc_dropout and btl: the weights to start from (empty: random).
  std::filesystem::path teacher;
  // Initial weights: teacher loop, a torchvision state_dict or a STUN
  // checkpoint; student, the ImageNet weights its teacher started from
  // (empty: as the teacher's sidecar records).
  std::filesystem::path pretrained;
  double dropout = 0.2;  // mc_dropout
  // The student (core/train/student.h): its loss form, epoch selection,
  // initial weights, variance head start and recall tolerance.
  std::string student_loss = "reference";      // reference | gaussian-nll
  std::string select = "ece";                  // ece | recall
  std::string init = "initial";                // initial | trained-teacher
  std::string variance_init = "inside-clamp";  // inside-clamp | pytorch
  double recall_tolerance = 0.01;
  // Data-parallel training (docs/commands/distributed.md): the job this
  // process is a rank of, from these options and the environment torchrun
  // sets. Only the training commands set `distributed`; the GUI, the demo
  // and the experiment train in one process.
  bool distributed = false;
  DistOptions dist;
};

// The options of a training command, each bound to its field of `request`
// (whose values are the defaults): `command` is "train-teacher",
// "train-student", "train-baseline", or "gui" for every option the GUI's
// dialog shows. Throws StunError for another command.
void describe_train_request(const std::string& command, TrainRequest& request, OptionSink& sink);

// What a training did: the best checkpoint, and the trainer's own result.
struct TrainOutcome {
  std::filesystem::path best_checkpoint;
  std::vector<BadImage> bad_images;  // skipped (skip_bad_images)
  TeacherTrainResult teacher;        // teacher, mc_dropout, btl
  StudentTrainResult student;        // student
  PfeTrainResult pfe;                // pfe
};

// Called on the worker thread after every epoch: the curves so far (for
// the GUI), and the trainer's own record (for the CLI's tables).
struct TrainEvents {
  std::function<void(const TrainingCurves&)> curves;
  std::function<void(const EpochRecord&)> teacher_epoch;  // teacher, mc_dropout, btl
  std::function<void(const StudentEpoch&)> student_epoch;
  std::function<void(const PfeEpoch&)> pfe_epoch;
};

// The methods a TrainRequest can train, in menu order.
const std::vector<std::string>& trainable_methods();
// The run-file kind of what `method` trains (student: "stun").
std::string trained_kind(const std::string& method);

// Trains. The curves are named "<out folder name>": epoch, loss and
// learning rate, then
//   teacher, mc_dropout, btl: "val recall@1";
//   student: "recall@1", "ece_recall@1" (validation), "sigma_sq_mean";
//   pfe: "val loss" (-MLS per pair), "sigma_sq_mean".
// Throws StunError naming the file at fault, or the request's problem (an
// unknown method, a student without teacher, a bad override).
TrainOutcome train_job(const TrainRequest& request, const TrainEvents& events,
                       const JobContext& ctx = {});

}  // namespace stun
