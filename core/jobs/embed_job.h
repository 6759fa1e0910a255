#pragma once
// Embedding a dataset split with one or more checkpoints into a run file,
// for the GUI's "Embed dataset..." (the same core job as `stun embed`). The
// settings both share are EmbedRequest fields whose options (name, help,
// default, range) describe_embed_request() describes once: `stun embed`
// parses into them, the GUI's embedding dialog takes its defaults, ranges
// and tooltips from them. Torch-free header: the LibTorch code stays in
// embed_job.cpp.

#include <filesystem>
#include <string>
#include <vector>

#include "core/util/options.h"
#include "core/util/progress.h"

namespace stun {

struct EmbedRequest {
  std::filesystem::path structure;  // *_<split>.mat, or an MSLS root or city folder
  std::vector<std::string> cities;  // MSLS: the cities (empty: every train_val city)
  bool keep_panoramas = false;      // MSLS: keep raw.csv's panoramas
  // Image folders; empty: found beside the structure file as `stun embed`
  // finds them (core/io/dataset_folder.h).
  std::filesystem::path db_root, q_root;
  std::vector<std::filesystem::path> checkpoints;
  std::filesystem::path out;  // run file, written atomically
  int mc_passes = 40;         // stochastic passes of an MC Dropout checkpoint
  bool pfe_by_mls = true;     // a PFE checkpoint also gives NAME_mls, ranked by MLS
};

// The options `stun embed` and the GUI's embedding dialog share, each bound
// to its field of `request` (whose values are the defaults): --data
// (structure), --cities, --keep-panoramas, --db-root, --q-root, --mc-passes
// and --out. --cities is one comma-separated list per value
// (split_city_list, core/io/msls.h).
void describe_embed_request(EmbedRequest& request, OptionSink& sink);

// One method of the run file to be written.
struct PlannedMethod {
  std::string name;  // the file's stem; its folder's name for best.pt / last.pt
  std::filesystem::path checkpoint;
  std::string kind;  // from the checkpoint's sidecar ("" for PyTorch files: decided on load)
  bool mls = false;  // ranked by the mutual likelihood score (kind pfe_mls)
};

// The methods `request` embeds, in order: one per checkpoint, named after
// the file (or, for best.pt/last.pt, after its folder, as `stun experiment`
// and the trainers lay them out), made unique with _2, _3...; a PFE
// checkpoint is followed by NAME_mls when request.pfe_by_mls. Reads only the
// sidecars; throws StunError naming a sidecar that is not valid JSON.
std::vector<PlannedMethod> plan_embedding(const EmbedRequest& request);

// Runs the embedding and writes the run file. Throws StunError naming the
// file at fault; Cancelled when ctx.stop says so.
void embed_to_run_file(const EmbedRequest& request, const JobContext& ctx = {});

// Adds the methods of `checkpoints` to the run file `run_path` (File >
// Train's "add the result to the open run"): the run's own dataset (names,
// positions, image roots) embedded with each, ranked to the run's depth K,
// named as plan_embedding() names them and made unique against the run's
// methods, appended with their training curves; the run's positives and
// radius are kept. Streamed (core/train's add_methods_to_run_file): the
// run's methods are copied block by block into a new file that replaces the
// old one only when complete, so memory does not grow with the run and a
// failure or a stop leaves the file as it was. Returns the names added.
// Throws StunError naming the file at fault, and for a run pooled from
// several cities (embed its MSLS folder with every checkpoint instead).
std::vector<std::string> add_to_run_file(const std::filesystem::path& run_path,
                                         const std::vector<std::filesystem::path>& checkpoints,
                                         int mc_passes = 40, const JobContext& ctx = {});

}  // namespace stun
