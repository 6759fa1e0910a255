#include "core/jobs/train_job.h"

#include <algorithm>

#include "core/dist/world.h"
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

// The method as the trainers name it: the CLI writes mc-dropout.
std::string trainer_method(const std::string& method) {
  return method == "mc-dropout" ? "mc_dropout" : method;
}

// What every trainer takes from the request the same way.
template <class Options>
void set_common(Options& o, const TrainRequest& r, const PlaceDataset& train,
                const PlaceDataset& val, const Preset& preset) {
  o.train = train;
  o.val = val;
  o.preset = preset;
  o.out_dir = r.out_dir;
  o.seed = uint64_t(r.seed);
  o.resume = r.resume;
  o.max_steps_per_epoch = r.max_steps_per_epoch;
  o.skip_bad_images = r.skip_bad_images;
}

}  // namespace

TrainOutcome train_job(const TrainRequest& request, const TrainEvents& events,
                       const JobContext& ctx) {
  const std::string method = trainer_method(request.method);
  const auto& known = trainable_methods();
  if (std::find(known.begin(), known.end(), method) == known.end())
    throw StunError("cannot train '" + request.method +
                    "': the methods are teacher, student, mc_dropout, btl and pfe");
  const bool from_teacher = method == "student" || method == "pfe";
  if (from_teacher && request.teacher.empty())
    throw StunError("training a " + method +
                    " needs the trained teacher's checkpoint (its best.pt)");
  if (from_teacher && !fs::exists(request.teacher))
    throw StunError(request.teacher.string() + ": no such teacher checkpoint");
  if (request.data.empty()) throw StunError("training needs a dataset folder");
  if (request.out_dir.empty()) throw StunError("training needs an output folder");
  Preset preset = preset_with(request.preset, request.overrides);
  // A rank of a data-parallel job joins it for the training's duration.
  const WorldScope world(request.distributed
                             ? resolve_dist_config(request.dist, process_environment(), false)
                             : std::nullopt);
  const PlaceDataset train = read_dataset_split(find_structure_file(request.data, "train"),
                                                request.db_root, request.q_root);
  const PlaceDataset val =
      read_dataset_split(find_structure_file(request.data, "val"), request.db_root, request.q_root);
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
    if (events.curves) events.curves(curves);
  };

  TrainOutcome out;
  if (from_teacher && request.epochs > 0) preset.student_epochs = int(request.epochs);
  if (method == "student") {
    StudentTrainOptions o;
    set_common(o, request, train, val, preset);
    o.teacher = request.teacher;
    o.loss_form = request.student_loss;
    o.select_by = request.select;
    o.init = request.init;
    o.variance_init = request.variance_init;
    o.pretrained = request.pretrained;
    o.recall_tolerance = request.recall_tolerance;
    o.on_epoch = [&](const StudentEpoch& e) {
      epoch_done({{"epoch", e.epoch},
                  {"loss", e.loss},
                  {"recall@1", e.val_recall1},
                  {"ece_recall@1", e.val_ece_r1},
                  {"sigma_sq_mean", e.sigma_sq_mean},
                  {"learning rate", e.learning_rate}});
      if (events.student_epoch) events.student_epoch(e);
    };
    out.student = train_student(o, ctx);
    out.best_checkpoint = out.student.best_checkpoint;
    out.bad_images = out.student.bad_images;
    return out;
  }
  if (method == "pfe") {
    PfeTrainOptions o;
    set_common(o, request, train, val, preset);
    o.teacher = request.teacher;
    o.on_epoch = [&](const PfeEpoch& e) {
      epoch_done({{"epoch", e.epoch},
                  {"loss", e.loss},
                  {"val loss", e.val_loss},
                  {"sigma_sq_mean", e.sigma_sq_mean},
                  {"learning rate", e.learning_rate}});
      if (events.pfe_epoch) events.pfe_epoch(e);
    };
    out.pfe = train_pfe(o, ctx);
    out.best_checkpoint = out.pfe.best_checkpoint;
    out.bad_images = out.pfe.bad_images;
    return out;
  }
  TeacherTrainOptions o;
  set_common(o, request, train, val, preset);
  if (request.epochs > 0) o.preset.epochs = int(request.epochs);
  o.method = method;
  // BTL has its own loss; its mining uses the triplet margin.
  o.loss = method == "btl" ? "triplet" : request.loss;
  o.dropout_p = request.dropout;
  // The baselines start from a trained teacher's weights when given.
  o.pretrained =
      method == "teacher" || request.teacher.empty() ? request.pretrained : request.teacher;
  o.on_epoch = [&](const EpochRecord& e) {
    epoch_done({{"epoch", e.epoch},
                {"loss", e.loss},
                {"val recall@1", e.val_recall1},
                {"learning rate", e.learning_rate}});
    if (events.teacher_epoch) events.teacher_epoch(e);
  };
  out.teacher = train_teacher(o, ctx);
  out.best_checkpoint = out.teacher.best_checkpoint;
  out.bad_images = out.teacher.bad_images;
  return out;
}

}  // namespace stun
