#pragma once
// Embedding images with a place network: batched inference under
// c10::InferenceMode in eval mode, while worker threads decode and
// preprocess the next images ahead of the network. Used by `stun embed`,
// training's cache refresh and validation.
//
// This header includes torch/torch.h: include it only from torch-heavy targets.

#include <filesystem>
#include <string>
#include <vector>

#include "core/jobs/evaluate_run.h"
#include "core/model/stun_net.h"
#include "core/util/matrix.h"
#include "core/util/progress.h"

namespace stun {

struct EmbedOptions {
  int input_size = 200;
  int64_t batch = 32;
  int loader_threads = 0;  // 0: one per core
};

struct Embeddings {
  MatrixF mu;        // N x D
  MatrixF sigma_sq;  // N x D (exp of the variance head), 0 columns for a teacher
};

// Embeds root/name for every name. A missing or undecodable image is an error
// naming its path. Reports progress under `stage`.
Embeddings embed_images(PlaceNet& net, const std::filesystem::path& root,
                        const std::vector<std::string>& names, const EmbedOptions& opt,
                        const std::string& stage, const JobContext& ctx = {});

// Loads and preprocesses root/name for every name in parallel: [N, 3, S, S].
torch::Tensor load_image_batch(const std::filesystem::path& root,
                               const std::vector<std::string>& names, const EmbedOptions& opt);

// Database and queries of a dataset split with one model, as the
// descriptors of a run-file method.
MethodDescriptors embed_dataset(PlaceNet& net, const std::string& method_name,
                                const std::string& kind, const PlaceDataset& dataset,
                                const EmbedOptions& opt, const JobContext& ctx = {});

}  // namespace stun
