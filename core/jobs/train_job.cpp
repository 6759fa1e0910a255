#include "core/jobs/train_job.h"

#include <algorithm>

#include "core/io/dataset_folder.h"
#include "core/model/presets.h"
#include "core/train/pfe.h"
#include "core/train/student.h"
#include "core/train/teacher.h"
#include "core/util/error.h"

namespace stun {
namespace fs = std::filesystem;

const std::vector<std::string>& trainable_methods() {
  static const std::vector<std::string> methods = {"teacher", "student", "mc_dropout", "btl",
                                                   "pfe"};
  return methods;
}

std::string trained_kind(const std::string& method) {
  return method == "student" ? "stun" : method;
}

namespace {

// What a student and a PFE head share: the splits, the teacher they learn
// from, the preset with its student epochs, the output and resume.
template <class Options>
void learn_from_teacher(Options& o, const TrainRequest& r, const PlaceDataset& train,
                        const PlaceDataset& val, const Preset& preset) {
  o.train = train;
  o.val = val;
  o.teacher = r.teacher;
  o.preset = preset;
  if (r.epochs > 0) o.preset.student_epochs = r.epochs;
  o.out_dir = r.out_dir;
  o.resume = r.resume;
  o.max_steps_per_epoch = r.max_steps_per_epoch;
}

}  // namespace

fs::path train_job(const TrainRequest& request,
                   const std::function<void(const TrainingCurves&)>& on_epoch,
                   const JobContext& ctx) {
  const auto& known = trainable_methods();
  if (std::find(known.begin(), known.end(), request.method) == known.end())
    throw StunError("cannot train '" + request.method +
                    "': the methods are teacher, student, mc_dropout, btl and pfe");
  const bool from_teacher = request.method == "student" || request.method == "pfe";
  if (from_teacher && request.teacher.empty())
    throw StunError("training a " + request.method +
                    " needs the trained teacher's checkpoint (its best.pt)");
  if (from_teacher && !fs::exists(request.teacher))
    throw StunError(request.teacher.string() + ": no such teacher checkpoint");
  const PlaceDataset train = read_dataset_split(find_structure_file(request.data, "train"));
  const PlaceDataset val = read_dataset_split(find_structure_file(request.data, "val"));
  Preset preset = preset_by_name(request.preset);
  TrainingCurves curves;
  curves.name = request.out_dir.filename().string();
  auto series = [&](const std::string& name) -> std::vector<double>& {
    for (auto& [n, v] : curves.series)
      if (n == name) return v;
    curves.series.emplace_back(name, std::vector<double>{});
    return curves.series.back().second;
  };
  auto epoch_done = [&](std::initializer_list<std::pair<const char*, double>> values) {
    for (const auto& [name, v] : values) series(name).push_back(v);
    if (on_epoch) on_epoch(curves);
  };

  if (request.method == "student") {
    StudentTrainOptions o;
    learn_from_teacher(o, request, train, val, preset);
    o.on_epoch = [&](const StudentEpoch& e) {
      epoch_done({{"epoch", e.epoch},
                  {"loss", e.loss},
                  {"recall@1", e.val_recall1},
                  {"ece_recall@1", e.val_ece_r1},
                  {"sigma_sq_mean", e.sigma_sq_mean},
                  {"learning rate", e.learning_rate}});
    };
    return train_student(o, ctx).best_checkpoint;
  }
  if (request.method == "pfe") {
    PfeTrainOptions o;
    learn_from_teacher(o, request, train, val, preset);
    o.on_epoch = [&](const PfeEpoch& e) {
      epoch_done({{"epoch", e.epoch},
                  {"loss", e.loss},
                  {"val loss", e.val_loss},
                  {"sigma_sq_mean", e.sigma_sq_mean},
                  {"learning rate", e.learning_rate}});
    };
    return train_pfe(o, ctx).best_checkpoint;
  }
  TeacherTrainOptions o;
  o.train = train;
  o.val = val;
  o.preset = preset;
  if (request.epochs > 0) o.preset.epochs = request.epochs;
  o.loss = request.loss;
  o.method = request.method;
  o.out_dir = request.out_dir;
  o.resume = request.resume;
  o.max_steps_per_epoch = request.max_steps_per_epoch;
  o.on_epoch = [&](const EpochRecord& e) {
    epoch_done({{"epoch", e.epoch},
                {"loss", e.loss},
                {"val recall@1", e.val_recall1},
                {"learning rate", e.learning_rate}});
  };
  return train_teacher(o, ctx).best_checkpoint;
}

}  // namespace stun
