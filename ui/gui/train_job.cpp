#include "ui/gui/train_job.h"

#include <system_error>

#include "core/io/structure_file.h"
#include "core/model/presets.h"
#include "core/train/teacher.h"
#include "core/util/error.h"

namespace stun::ui {
namespace fs = std::filesystem;
namespace {

// The split's structure file in data/structure (or data), roots beside it.
PlaceDataset split_of(const fs::path& data, const std::string& split) {
  std::error_code ec;
  fs::path dir = fs::is_directory(data / "structure", ec) ? data / "structure" : data;
  if (!fs::is_directory(dir, ec)) throw StunError(data.string() + ": not a dataset folder");
  fs::path found;
  const std::string suffix = "_" + split + ".mat";
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (n.size() > suffix.size() && n.compare(n.size() - suffix.size(), suffix.size(), suffix) == 0)
      found = e.path();
  }
  if (found.empty()) throw StunError(dir.string() + ": no *" + suffix + " structure file");
  PlaceDataset d = read_structure_file(found);
  const fs::path base = dir.filename() == "structure" ? dir.parent_path() : dir;
  d.db_root = (base / "database").string();
  d.q_root = (base / "queries").string();
  return d;
}

}  // namespace

fs::path train_teacher_job(const TrainRequest& request,
                           const std::function<void(const TrainingCurves&)>& on_epoch,
                           const JobContext& ctx) {
  TeacherTrainOptions o;
  o.train = split_of(request.data, "train");
  o.val = split_of(request.data, "val");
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

}  // namespace stun::ui
