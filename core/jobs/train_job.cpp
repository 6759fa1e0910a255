#include "core/jobs/train_job.h"

#include "core/io/dataset_folder.h"
#include "core/model/presets.h"
#include "core/train/teacher.h"
#include "core/util/error.h"

namespace stun {
namespace fs = std::filesystem;
fs::path train_teacher_job(const TrainRequest& request,
                           const std::function<void(const TrainingCurves&)>& on_epoch,
                           const JobContext& ctx) {
  TeacherTrainOptions o;
  o.train = read_dataset_split(find_structure_file(request.data, "train"));
  o.val = read_dataset_split(find_structure_file(request.data, "val"));
  o.preset = preset_by_name(request.preset);
  if (request.epochs > 0) o.preset.epochs = request.epochs;
  o.loss = request.loss;
  o.out_dir = request.out_dir;
  o.max_steps_per_epoch = request.max_steps_per_epoch;
  TrainingCurves curves;
  curves.name = request.out_dir.filename().string();
  curves.series = {{"epoch", {}}, {"loss", {}}, {"val recall@1", {}}, {"learning rate", {}}};
  o.on_epoch = [&](const EpochRecord& e) {
    curves.series[0].second.push_back(e.epoch);
    curves.series[1].second.push_back(e.loss);
    curves.series[2].second.push_back(e.val_recall1);
    curves.series[3].second.push_back(e.learning_rate);
    if (on_epoch) on_epoch(curves);
  };
  const TeacherTrainResult r = train_teacher(o, ctx);
  return r.best_checkpoint;
}

}  // namespace stun
