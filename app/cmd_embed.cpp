// stun embed: embed a dataset split with one or more models into a run file.

#include <filesystem>
#include <iostream>
#include <set>
#include <sstream>

#include "app/args.h"
#include "app/commands.h"
#include "app/print_metrics.h"
#include "app/terminal.h"
#include "core/io/dataset_folder.h"
#include "core/io/msls.h"
#include "core/jobs/evaluate_run.h"
#include "core/train/embed.h"
#include "core/train/model_file.h"
#include "core/util/error.h"

namespace stun::cli {
namespace fs = std::filesystem;
int cmd_embed(const Argv& argv) {
  Args a(
      "embed",
      "stun embed --data STRUCT_FILE [--db-root DIR] [--q-root DIR] --model NAME=CKPT [--model "
      "...] "
      "--out run.h5\n"
      "       stun embed --data MSLS_DIR [--cities cph,sf] [--keep-panoramas] --model NAME=CKPT "
      "--out run.h5",
      "Embeds the database and queries of a dataset split with each model and writes the run file\n"
      "(descriptors, variances, retrieval, positives) that eval, report and the GUI read. A\n"
      "model's architecture is recognised from its file: this project's checkpoints (with their\n"
      "JSON sidecar), PyTorch torch.save files in the released STUN layout (ckpt.pth.tar, teacher\n"
      "or student), torchvision resnet18/resnet50 state_dicts, and TorchScript models "
      "(torch.jit.save)\n"
      "whose forward returns mu or (mu, sigma_sq). The baselines are recognised from their\n"
      "sidecar: MC Dropout (N stochastic passes, mu = their mean, sigma^2 = their variance), BTL\n"
      "(Ds = 1), PFE (sigma^2 from its head; NAME=CKPT:mls gives the 'PFE w/ MLS' ranking).\n"
      "An MSLS folder (the root holding train_val/, or one city's folder) is embedded city by\n"
      "city: each city's queries are ranked against its own database, positives lie within\n"
      "25 m, panoramas are left out, and night / view_direction / control_panel / sequence\n"
      "become query attributes. The run pools the cities; eval shows each city and the pool.",
      {{"data", "STRUCT_FILE|MSLS_DIR", "NetVLAD structure .mat of the split, or an MSLS folder"},
       {"cities", "LIST", "MSLS cities to embed, comma separated (default: every train_val city)"},
       {"keep-panoramas", "", "MSLS: keep the panoramas raw.csv marks (left out by default)"},
       {"db-root", "DIR", "database image root (default: the dataset's database/ folder)"},
       {"q-root", "DIR", "query image root (default: the dataset's queries/ folder)"},
       {"model", "NAME=CKPT[:mls]",
        "a method name and its model file; ':mls' ranks by PFE's mutual likelihood score", true},
       {"mc-passes", "N", "stochastic passes for an MC Dropout model (default 40)"},
       {"input-size", "PX", "input side for PyTorch files, which do not record it (default 200)"},
       {"batch", "N", "images per forward pass (default 32)"},
       {"radius", "M", "positive radius (default sqrt(nonTrivPosDistSqThr))"},
       {"k", "K", "retrieval depth stored per query (default 10)"},
       {"out", "FILE", "run file to write"}});
  if (!a.parse(argv)) return 0;
  auto data = a.get("data");
  auto out = a.get("out");
  if (!data) throw StunError("stun embed: --data STRUCT_FILE is required");
  if (!out) throw StunError("stun embed: --out FILE is required");
  const auto models = a.get_all("model");
  if (models.empty()) throw StunError("stun embed: give at least one --model NAME=CKPT");
  DatasetSource source;
  source.path = *data;
  source.db_root = a.get_or("db-root", "");
  source.q_root = a.get_or("q-root", "");
  if (auto c = a.get("cities")) {
    source.cities = split_city_list(*c);
    if (source.cities.empty()) throw StunError("stun embed: --cities names no city");
  }
  source.keep_panoramas = a.has("keep-panoramas");
  const auto places = read_dataset_source(source);
  for (const auto& [city, d] : places) {
    if (city.empty()) continue;
    std::cout << "MSLS city " << city << ": " << d.num_db() << " database images, "
              << d.num_queries() << " queries\n";
  }
  const PlaceDataset& d = places.front().second;
  EmbedRunOptions eo;
  eo.input_size_override = int(a.get_int("input-size", 0));
  eo.batch = a.get_int("batch", 32);
  eo.radius_m = a.get_double("radius", d.stun_radius());
  eo.k = a.get_int("k", 10);
  eo.mc_passes = int(a.get_int("mc-passes", 40));
  std::vector<ModelSpec> specs;
  for (const auto& spec : models) specs.push_back(parse_model_spec(spec));
  TerminalProgress bar;
  std::set<std::string> described;  // an MSLS run loads each model once per city
  eo.on_model = [&](const ModelSpec& m, const ModelInfo& info) {
    if (!described.insert(m.name).second) return;
    bar.finish();
    const std::string arch =
        info.source == "TorchScript" ? "TorchScript" : to_string(info.net.arch);
    std::cout << m.name << ": " << arch << " " << info.kind << " from " << m.file.string() << " ("
              << info.source << "), D = " << info.dim << ", Ds = " << info.sigma_dim << ", input "
              << info.input_size << " px\n";
  };
  // The database goes to the file block by block as it is embedded. The run
  // is evaluated before the file is committed: a run whose evaluation fails
  // (no query with a positive, say) is not left behind as if it were
  // complete, nor is one stopped by Ctrl-C.
  std::ostringstream table;
  embed_places_to_file(
      places, specs, eo, *out,
      [&](const RunFile& run) {
        evaluate_and_print(table, run, {}, bar.context(), [&] { bar.finish(); });
      },
      bar.context());
  std::cout << table.str() << "run file: " << *out << "\n";
  return 0;
}

}  // namespace stun::cli
