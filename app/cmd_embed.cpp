// stun embed: embed a dataset split with one or more models into a run file.
// The options it shares with the GUI's embedding dialog are EmbedRequest's
// (describe_embed_request, core/jobs/embed_job.h); the models and the
// embedding's own settings are declared here.

#include <filesystem>
#include <iostream>
#include <memory>
#include <set>
#include <sstream>

#include "app/commands.h"
#include "app/launcher.h"
#include "app/print_metrics.h"
#include "app/terminal.h"
#include "core/dist/dist_config.h"
#include "core/dist/world.h"
#include "core/io/dataset_folder.h"
#include "core/io/msls.h"
#include "core/jobs/embed_job.h"
#include "core/jobs/evaluate_run.h"
#include "core/train/embed.h"
#include "core/train/model_file.h"
#include "core/util/error.h"
#include "core/util/text.h"

namespace stun::cli {

namespace {

// The command line of `stun embed`: the shared options, then its own.
struct EmbedArgs {
  EmbedRequest request;             // --data, --cities, ..., --mc-passes, --out
  std::vector<std::string> models;  // NAME=CKPT[:mls]
  int input_size = 0;               // 0: the model file's own (PyTorch files: 200)
  int64_t batch = 32;
  double radius = 0;  // when --radius is given; else the dataset's
  int64_t k = 10;
  int64_t block_rows = 0;         // 0: about 64 MiB of descriptors per block
  DistOptions dist;               // --nproc, --dist-url, --rank, ... (core/dist/dist_config.h)
  const CLI::App* cmd = nullptr;  // where they were parsed

  // Whether option `option` (without dashes) was given.
  bool has(const std::string& option) const { return given(*cmd, option); }
};

// A rank other than 0 of a data-parallel embedding: its share of the
// database, nothing printed, nothing written (rank 0 writes the run).
void run_embed_rank(const EmbedArgs& a, const DatasetSource& source, EmbedRunOptions eo,
                    const std::vector<ModelSpec>& specs) {
  const auto places = read_dataset_source(source);
  embed_places_to_file(places, specs, eo, a.request.out, {}, quiet_context());
}

int run_embed(const EmbedArgs& a) {
  // Checked before any rank starts: a bad job is one message, not N.
  const auto job = resolve_dist_config(a.dist, process_environment(), false);
  if (a.dist.nproc > 0) return launch_local_ranks(a.dist.nproc, 10.0);
  const WorldScope world(job);
  DatasetSource source;
  source.path = a.request.structure;
  source.db_root = a.request.db_root;
  source.q_root = a.request.q_root;
  for (const std::string& list : a.request.cities)
    for (std::string& c : split_city_list(list)) source.cities.push_back(std::move(c));
  if (a.has("cities") && source.cities.empty())
    throw StunError("stun embed: --cities names no city");
  source.keep_panoramas = a.request.keep_panoramas;
  std::vector<ModelSpec> specs;
  for (const auto& spec : a.models) specs.push_back(parse_model_spec(spec));
  if (job && job->rank != 0) {
    EmbedRunOptions eo;
    eo.input_size_override = a.input_size;
    eo.batch = a.batch;
    eo.k = a.k;
    eo.block_rows = a.block_rows;
    eo.mc_passes = a.request.mc_passes;
    if (a.has("radius")) eo.radius_m = a.radius;
    run_embed_rank(a, source, eo, specs);
    return 0;
  }
  const auto places = read_dataset_source(source);
  for (const auto& [city, d] : places) {
    if (city.empty()) continue;
    std::cout << "MSLS city " << shown(city) << ": " << d.num_db() << " database images, "
              << d.num_queries() << " queries\n";
  }
  const PlaceDataset& d = places.front().second;
  EmbedRunOptions eo;
  eo.input_size_override = a.input_size;
  eo.batch = a.batch;
  eo.radius_m = a.has("radius") ? a.radius : d.stun_radius();
  eo.k = a.k;
  eo.block_rows = a.block_rows;
  eo.mc_passes = a.request.mc_passes;
  TerminalProgress bar;
  std::set<std::string> described;  // an MSLS run loads each model once per city
  eo.on_model = [&](const ModelSpec& m, const ModelInfo& info) {
    if (!described.insert(m.name).second) return;
    bar.finish();
    const std::string arch =
        info.source == "TorchScript" ? "TorchScript" : to_string(info.net.arch);
    std::cout << shown(m.name) << ": " << arch << " " << shown(info.kind) << " from "
              << shown(m.file.string()) << " (" << shown(info.source) << "), D = " << info.dim
              << ", Ds = " << info.sigma_dim << ", input " << info.input_size << " px\n";
  };
  // The database goes to the file block by block as it is embedded. The run
  // is evaluated before the file is committed: a run whose evaluation fails
  // (no query with a positive, say) is not left behind as if it were
  // complete, nor is one stopped by Ctrl-C.
  std::ostringstream table;
  embed_places_to_file(
      places, specs, eo, a.request.out,
      [&](const RunFile& run) {
        evaluate_and_print(table, run, {}, bar.context(), [&] { bar.finish(); });
      },
      bar.context());
  std::cout << table.str() << "run file: " << a.request.out.string() << "\n";
  return 0;
}

}  // namespace

Run define_embed(CLI::App& cmd) {
  describe(
      cmd,
      "Embeds the database and queries of a dataset split with each model and writes the run file\n"
      "(descriptors, variances, retrieval, positives) that eval, report and the GUI read. A\n"
      "model's architecture is recognised from its file: this project's checkpoints (with their\n"
      "JSON sidecar), PyTorch torch.save files in the released STUN layout (ckpt.pth.tar, teacher\n"
      "or student), torchvision resnet18/resnet50 state_dicts, and TorchScript models\n"
      "(torch.jit.save) whose forward returns mu or (mu, sigma_sq). The baselines are recognised\n"
      "from their sidecar: MC Dropout (N stochastic passes, mu = their mean, sigma^2 = their\n"
      "variance), BTL (Ds = 1), PFE (sigma^2 from its head; NAME=CKPT:mls gives the 'PFE w/ MLS'\n"
      "ranking).\n"
      "An MSLS folder (the root holding train_val/, or one city's folder) is embedded city by\n"
      "city: each city's queries are ranked against its own database, positives lie within\n"
      "25 m, panoramas are left out, and night / view_direction / control_panel / sequence\n"
      "become query attributes. The run pools the cities; eval shows each city and the pool.");
  auto a = std::make_shared<EmbedArgs>();
  a->cmd = &cmd;
  CliOptions o(cmd);
  describe_embed_request(a->request, o);
  // One comma-separated list, as before (not repeatable).
  cmd.get_option("--cities")->expected(1);
  o.texts(OptionDoc("model", "NAME=CKPT[:mls]",
                    "a method name and its model file; ':mls' ranks by PFE's mutual likelihood "
                    "score (repeatable)")
              .must_be_given(),
          a->models);
  o.integer(OptionDoc("input-size", "PX", "input side for PyTorch files, which do not record it"),
            a->input_size);
  cmd.get_option("--input-size")->default_str("200");
  o.integer(OptionDoc("batch", "N", "images per forward pass"), a->batch);
  o.real(OptionDoc("radius", "M", "positive radius in metres"), a->radius);
  cmd.get_option("--radius")->default_str("sqrt(nonTrivPosDistSqThr)");
  o.integer(OptionDoc("k", "K", "retrieval depth stored per query"), a->k);
  o.integer(OptionDoc("block-rows", "N",
                      "database images embedded, ranked and written per block; what memory holds "
                      "of the database, and a data-parallel job's unit of work (0: about 64 MiB "
                      "of descriptors)")
                .at_least(0),
            a->block_rows);
  describe_dist_options(a->dist, o);
  show_dist_defaults(cmd);
  return [a] { return run_embed(*a); };
}

}  // namespace stun::cli
