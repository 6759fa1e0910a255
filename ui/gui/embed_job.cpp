#include "ui/gui/embed_job.h"

#include "core/io/run_file.h"
#include "core/io/structure_file.h"
#include "core/train/embed.h"
#include "core/util/error.h"

namespace stun::ui {
namespace fs = std::filesystem;

void embed_to_run_file(const EmbedRequest& request, const JobContext& ctx) {
  if (request.checkpoints.empty()) throw StunError("embedding needs at least one checkpoint");
  PlaceDataset d = read_structure_file(request.structure);
  // The synthetic city's layout: <data>/structure/*.mat, <data>/database, <data>/queries.
  fs::path base = request.structure.parent_path();
  if (base.filename() == "structure") base = base.parent_path();
  d.db_root = (base / "database").string();
  d.q_root = (base / "queries").string();
  std::vector<ModelSpec> models;
  for (const auto& c : request.checkpoints) models.push_back({c.stem().string(), c});
  RunFile run = embed_run(d, models, EmbedRunOptions{}, ctx);
  ctx.check_stop();
  write_run_file(request.out, run);
}

}  // namespace stun::ui
