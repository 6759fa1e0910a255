#include "core/jobs/embed_job.h"

#include <algorithm>
#include <fstream>
#include <set>

#include "core/io/dataset_folder.h"
#include "core/io/run_file.h"
#include "core/train/embed.h"
#include "core/train/model_file.h"
#include "core/util/error.h"

namespace stun {
namespace fs = std::filesystem;
namespace {

// The kind a checkpoint's sidecar records, "" without a sidecar.
std::string sidecar_kind(const fs::path& checkpoint) {
  const fs::path side = sidecar_path(checkpoint);
  std::ifstream in(side);
  if (!in) return "";
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    return j.value("kind", std::string());
  } catch (const nlohmann::json::exception& e) {
    throw StunError(side.string() + ": not a valid checkpoint sidecar: " + e.what());
  }
}

std::string base_name(const fs::path& checkpoint) {
  std::string stem = checkpoint.stem().string();
  const fs::path folder = checkpoint.parent_path().filename();
  if ((stem == "best" || stem == "last") && !folder.empty() && folder != "." && folder != "..")
    return folder.string();
  return stem;
}

}  // namespace

std::vector<PlannedMethod> plan_embedding(const EmbedRequest& request) {
  std::vector<PlannedMethod> plan;
  std::set<std::string> used;
  auto unique = [&](const std::string& name) {
    std::string n = name;
    for (int i = 2; used.count(n); ++i) n = name + "_" + std::to_string(i);
    used.insert(n);
    return n;
  };
  for (const fs::path& c : request.checkpoints) {
    PlannedMethod m;
    m.checkpoint = c;
    m.kind = sidecar_kind(c);
    m.name = unique(base_name(c));
    plan.push_back(m);
    if (m.kind == "pfe" && request.pfe_by_mls) {
      PlannedMethod mls = m;
      mls.name = unique(m.name + "_mls");
      mls.kind = "pfe_mls";
      mls.mls = true;
      plan.push_back(mls);
    }
  }
  return plan;
}

void embed_to_run_file(const EmbedRequest& request, const JobContext& ctx) {
  if (request.checkpoints.empty()) throw StunError("embedding needs at least one checkpoint");
  if (request.mc_passes < 1) throw StunError("the number of MC Dropout passes must be at least 1");
  // The image folders by the rule `stun embed` uses (core/io/dataset_folder.h).
  DatasetSource source{request.structure, request.db_root, request.q_root, request.cities,
                       request.keep_panoramas};
  const auto places = read_dataset_source(source);
  std::vector<ModelSpec> models;
  for (const PlannedMethod& m : plan_embedding(request))
    models.push_back({m.name, m.checkpoint, m.mls});
  EmbedRunOptions options;
  options.mc_passes = request.mc_passes;
  embed_places_to_file(places, models, options, request.out, {}, ctx);
}

std::vector<std::string> add_to_run_file(const fs::path& run_path,
                                         const std::vector<fs::path>& checkpoints, int mc_passes,
                                         const JobContext& ctx) {
  if (checkpoints.empty()) throw StunError("adding to a run needs at least one checkpoint");
  // Without descriptors: the file's methods are copied block by block.
  const RunFile run = read_run_file(run_path, RunReadOptions(false));
  if (run.methods.empty()) throw StunError(run_path.string() + ": the run has no method");
  EmbedRequest request;
  request.checkpoints = checkpoints;
  std::set<std::string> used;
  for (const MethodRecord& m : run.methods) used.insert(m.name);
  std::vector<ModelSpec> models;
  std::vector<std::string> names;
  for (const PlannedMethod& m : plan_embedding(request)) {
    std::string n = m.name;
    for (int i = 2; used.count(n); ++i) n = m.name + "_" + std::to_string(i);
    used.insert(n);
    models.push_back({n, m.checkpoint, m.mls});
    names.push_back(n);
  }
  EmbedRunOptions options;
  options.mc_passes = mc_passes;
  options.radius_m = run.radius_m;
  options.k = run.methods.front().retrieval.k();
  add_methods_to_run_file(run_path, run, models, options, ctx);
  return names;
}

}  // namespace stun
