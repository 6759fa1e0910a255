// stun embed: embed a dataset split with one or more models into a run file.

#include <filesystem>
#include <iostream>

#include "app/args.h"
#include "app/commands.h"
#include "app/print_metrics.h"
#include "app/terminal.h"
#include "core/io/structure_file.h"
#include "core/jobs/evaluate_run.h"
#include "core/train/embed.h"
#include "core/train/model_file.h"
#include "core/util/error.h"

namespace stun::cli {
namespace fs = std::filesystem;
namespace {

// The image roots of a structure file: given, or the dataset's own
// database/ and queries/ folders (beside the structure folder, as the
// synthetic city and the NetVLAD layout keep them).
std::string default_root(const fs::path& structure, const std::string& folder) {
  std::error_code ec;
  for (const fs::path& dir :
       {structure.parent_path().parent_path() / folder, structure.parent_path() / folder}) {
    if (fs::is_directory(dir, ec)) return dir.string();
  }
  throw StunError(structure.string() + ": no '" + folder + "' folder beside it; give --" +
                  (folder == "database" ? "db-root" : "q-root") + " DIR");
}

}  // namespace

int cmd_embed(const Argv& argv) {
  Args a(
      "embed",
      "stun embed --data STRUCT_FILE [--db-root DIR] [--q-root DIR] --model NAME=CKPT [--model "
      "...] "
      "--out run.h5",
      "Embeds the database and queries of a dataset split with each model and writes the run file\n"
      "(descriptors, variances, retrieval, positives) that eval, report and the GUI read. A\n"
      "model's architecture is recognised from its file: this project's checkpoints (with their\n"
      "JSON sidecar), PyTorch torch.save files in the released STUN layout (ckpt.pth.tar, teacher\n"
      "or student) and torchvision resnet18/resnet50 state_dicts.",
      {{"data", "STRUCT_FILE", "NetVLAD structure .mat of the split"},
       {"db-root", "DIR", "database image root (default: the dataset's database/ folder)"},
       {"q-root", "DIR", "query image root (default: the dataset's queries/ folder)"},
       {"model", "NAME=CKPT", "a method name and its model file", true},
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
  PlaceDataset d = read_structure_file(*data);
  d.db_root = a.get_or("db-root", "");
  d.q_root = a.get_or("q-root", "");
  if (d.db_root.empty()) d.db_root = default_root(*data, "database");
  if (d.q_root.empty()) d.q_root = default_root(*data, "queries");
  const int input_override = int(a.get_int("input-size", 0));
  EmbedOptions eo;
  eo.batch = a.get_int("batch", 32);
  TerminalProgress bar;
  std::vector<MethodDescriptors> methods;
  std::vector<ModelInfo> infos;
  std::vector<std::string> files;
  for (const auto& spec : models) {
    const auto eq = spec.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == spec.size()) {
      throw StunError("--model expects NAME=CKPT, got '" + spec + "'");
    }
    const std::string name = spec.substr(0, eq), file = spec.substr(eq + 1);
    for (const auto& m : methods) {
      if (m.name == name) throw StunError("--model: the name '" + name + "' is used twice");
    }
    LoadedModel lm = load_model(file, input_override > 0 ? input_override : 200);
    if (input_override > 0) lm.info.input_size = input_override;
    eo.input_size = lm.info.input_size;
    std::cout << name << ": " << to_string(lm.info.net.arch) << " " << lm.info.kind << " from "
              << file << " (" << lm.info.source << "), input " << lm.info.input_size << " px\n";
    methods.push_back(embed_dataset(lm.net, name, lm.info.kind, d, eo, bar.context()));
    infos.push_back(lm.info);
    files.push_back(file);
  }
  const int64_t k = a.get_int("k", 10);
  RunFile run =
      build_run(d, std::move(methods), a.get_double("radius", d.stun_radius()), k, bar.context());
  for (size_t i = 0; i < run.methods.size(); ++i) {
    run.methods[i].backbone = to_string(infos[i].net.arch);
    run.methods[i].loss = infos[i].loss;
    run.methods[i].checkpoint = fs::absolute(files[i]).string();
    run.methods[i].input_size = infos[i].input_size;
  }
  write_run_file(*out, run);
  EvaluatedRun result = evaluate_run(run, {}, bar.context());
  bar.finish();
  print_evaluation(std::cout, result);
  std::cout << "run file: " << *out << "\n";
  return 0;
}

}  // namespace stun::cli
