#pragma once
// Embedding images with a place network: batched inference under
// c10::InferenceMode in eval mode, while worker threads decode and
// preprocess the next images ahead of the network. Used by `stun embed`,
// training's cache refresh and validation.
//
// This header includes torch/torch.h: include it only from torch-heavy targets.

#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/io/run_file.h"
#include "core/model/folded_net.h"
#include "core/model/stun_net.h"
#include "core/train/image_cache.h"
#include "core/train/model_file.h"
#include "core/util/matrix.h"
#include "core/util/progress.h"

namespace stun {

struct EmbedOptions {
  int input_size = 200;
  int64_t batch = 32;
  int loader_threads = 0;  // 0: one per core
  // Inference in channels-last layout (Embedder::use_channels_last); for
  // models that are not trained further (stun embed, not training's cache).
  // Only where the net cannot be folded: a PlaceNet that FoldedNet
  // supports always runs as one (Embedder::fold_for_inference), built from
  // the weights as they are when the call starts.
  bool channels_last = false;
  // Decoded images kept between calls (the trainers'; null: decode every time).
  std::shared_ptr<ImageCache> images;
};

struct Embeddings {
  MatrixF mu;        // N x D
  MatrixF sigma_sq;  // N x Ds (exp of the variance head), 0 columns for a teacher
};

// What embed_images runs: a PlaceNet, or a TorchScript module whose forward
// returns mu or (mu, sigma_sq). Cheap to copy (shares the model).
class Embedder {
 public:
  Embedder(PlaceNet net);  // NOLINT(google-explicit-constructor): a net is an embedder
  explicit Embedder(const LoadedModel& model);

  int64_t dim() const { return dim_; }
  int64_t sigma_dim() const { return sigma_dim_; }  // 0: no variance
  bool is_training() const;
  void set_training(bool on);
  // MC Dropout: a PlaceNet with dropout_p > 0 runs `passes` stochastic
  // forward passes per batch; mu = mean of the passes' mu, sigma_sq = their
  // per-dimension (population) variance, so Ds = D. 1 (the default) is one
  // plain pass, as training's cache refresh and validation use.
  void set_passes(int passes);
  int passes() const { return passes_; }
  // mu [B, D] and sigma_sq [B, Ds] (undefined when Ds = 0), float32,
  // contiguous, on the CPU whatever the compute device. For a PlaceNet
  // sigma_sq is exp of the variance head (docs/method.md "Heads").
  std::pair<torch::Tensor, torch::Tensor> run(const torch::Tensor& images);
  // Converts the network's convolution weights to NHWC (channels-last) and
  // runs inputs in that layout: oneDNN's convolutions are about 1.3-1.4x
  // faster so on this CPU. Changes the shared net's parameters in place, so
  // only for nets that are not trained further.
  void use_channels_last();
  // Runs the net from here on as a FoldedNet of its current weights, in
  // eval mode (core/model/folded_net.h); returns false, changing nothing,
  // for a net FoldedNet does not support (MC Dropout, TorchScript, no
  // oneDNN). set_training(true) drops the folded copy.
  bool fold_for_inference();

 private:
  PlaceNet net_{nullptr};
  std::shared_ptr<FoldedNet> folded_;
  std::shared_ptr<torch::jit::Module> script_;
  int64_t dim_ = 0, sigma_dim_ = 0;
  bool channels_last_ = false;
  int passes_ = 1;
};

// Embeds root/name for every name. A missing or undecodable image is an error
// naming its path. Reports progress under `stage`.
Embeddings embed_images(Embedder model, const std::filesystem::path& root,
                        const std::vector<std::string>& names, const EmbedOptions& opt,
                        const std::string& stage, const JobContext& ctx = {});

// embed_images across the ranks of a data-parallel job (core/dist/world.h):
// each rank embeds a contiguous share of whole batches and every rank gets
// every row, each computed in the batch one process computes it in.
// embed_images itself in one process. Training's cache and validation.
Embeddings embed_images_shared(Embedder model, const std::filesystem::path& root,
                               const std::vector<std::string>& names, const EmbedOptions& opt,
                               const std::string& stage, const JobContext& ctx = {});

// embed_images, handing the embeddings over in blocks of `block_rows` rows
// (the last may be shorter) as they are computed, so that the caller need
// not hold them all: on_block(first_row, block).
using EmbeddingBlockFn = std::function<void(int64_t first_row, Embeddings&& block)>;
void embed_images_in_blocks(Embedder model, const std::filesystem::path& root,
                            const std::vector<std::string>& names, const EmbedOptions& opt,
                            const std::string& stage, int64_t block_rows,
                            const EmbeddingBlockFn& on_block, const JobContext& ctx = {});

// Loads and preprocesses root/name for every name in parallel: [N, 3, S, S].
torch::Tensor load_image_batch(const std::filesystem::path& root,
                               const std::vector<std::string>& names, const EmbedOptions& opt);

// A model file to embed with, under a method name. `mls` ranks the
// database by PFE's mutual likelihood score instead of L2 (method kind
// pfe_mls; the file must have a variance with Ds = D).
struct ModelSpec {
  std::string name;
  std::filesystem::path file;
  bool mls = false;
};

// Parses "NAME=CKPT" or "NAME=CKPT:mls" (the `stun embed --model` value);
// throws StunError naming the value when it has no '='.
ModelSpec parse_model_spec(const std::string& value);

struct EmbedRunOptions {
  int input_size_override = 0;  // 0: the checkpoint's own (PyTorch files: 200)
  int64_t batch = 32;
  double radius_m = 0;  // 0: the dataset's sqrt(nonTrivPosDistSqThr)
  int mc_passes = 40;   // stochastic passes for an MC Dropout model (kind mc_dropout)
  int64_t k = 10;
  // Database rows embedded, ranked and stored per block; 0: about 64 MiB of
  // descriptors and variances (4,096 rows at D = Ds = 2,048).
  int64_t block_rows = 0;
  // Called once per model after loading, before embedding (for a log line).
  std::function<void(const ModelSpec&, const ModelInfo&)> on_model;
};

// The embedding job of `stun embed` and `stun demo`: loads each model
// (architecture recognised from the file), embeds the dataset's queries,
// then its database in blocks, each block ranked against the queries as it
// comes (the exact K nearest of the whole database, RankingStream), and
// returns the run with positives and each method's backbone, loss,
// checkpoint and input size, plus the per-epoch training curves recorded in
// the checkpoints' sidecars. An MC Dropout checkpoint is embedded with
// opt.mc_passes passes (seeded per split); a file given twice (e.g. as pfe
// and pfe_mls) is embedded once. Throws StunError for a repeated method
// name, naming the model file when its output is not finite.
RunFile embed_run(const PlaceDataset& dataset, const std::vector<ModelSpec>& models,
                  const EmbedRunOptions& opt, const JobContext& ctx = {});

// embed_run, streamed into the run file `out` (RunFileStream): each
// database block goes to the file as it is computed, so memory holds the
// queries and one block per model, not the database. Before the file is
// committed, `before_commit` sees the run as the GUI opens it (retrieval,
// positives, the query variances; no descriptors) and may throw to leave no
// file: `stun embed` evaluates it first. An error or a stop (Ctrl-C)
// leaves no file at `out`; a killed process leaves a temporary beside it
// that no reader takes for a run. Returns that view of the run. A dataset
// pooled from cities (ranked within each city) is embedded in memory, then
// written.
RunFile embed_run_to_file(const PlaceDataset& dataset, const std::vector<ModelSpec>& models,
                          const EmbedRunOptions& opt, const std::filesystem::path& out,
                          const std::function<void(const RunFile&)>& before_commit = {},
                          const JobContext& ctx = {});

// Adds `models` to the run file `path` as new methods, streamed: `existing`
// is that file read without descriptors (read_run_file(path, {false})). Its
// methods are copied into a new file beside it a block of rows at a time,
// the new ones are embedded into it as embed_run_to_file does (same
// positives, radius, dates; opt.k should be the run's depth), and the new
// file replaces `path` only when complete: an error or a stop leaves `path`
// as it was. Memory holds a block and the queries, not the run. New names
// must not be the run's (StunError); a model's training curves are added
// unless the run has curves of that name. Returns the run as viewers read
// it (no descriptors). A run pooled from cities is refused.
RunFile add_methods_to_run_file(const std::filesystem::path& path, const RunFile& existing,
                                const std::vector<ModelSpec>& models, const EmbedRunOptions& opt,
                                const JobContext& ctx = {});

// Several places (MSLS cities, read_dataset_source): each embedded and
// ranked alone with embed_run, then pooled into one run (pool_runs in
// core/retrieval/pooled_run.h). One unnamed place is embed_run itself.
RunFile embed_places(const std::vector<std::pair<std::string, PlaceDataset>>& places,
                     const std::vector<ModelSpec>& models, const EmbedRunOptions& opt,
                     const JobContext& ctx = {});

// embed_places into the run file `out`: one unnamed place is streamed
// (embed_run_to_file); several cities are embedded in memory city by city,
// pooled, shown to `before_commit`, then written.
RunFile embed_places_to_file(const std::vector<std::pair<std::string, PlaceDataset>>& places,
                             const std::vector<ModelSpec>& models, const EmbedRunOptions& opt,
                             const std::filesystem::path& out,
                             const std::function<void(const RunFile&)>& before_commit = {},
                             const JobContext& ctx = {});

}  // namespace stun
