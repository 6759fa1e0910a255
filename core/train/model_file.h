#pragma once
// Loading and saving place-recognition models. A file's architecture is
// recognised from the file itself: the project's own checkpoints carry a
// JSON sidecar; PyTorch torch.save files (the released STUN ckpt.pth.tar, a
// torchvision resnet state_dict) are matched against every known network by
// their state names and shapes.
//
// This header includes torch/torch.h: include it only from torch-heavy targets.

#include <filesystem>
#include <functional>
#include <ostream>
#include <string>

#include <torch/script.h>

#include <memory>

#include <nlohmann/json.hpp>

#include "core/model/stun_net.h"

namespace stun {

struct ModelInfo {
  PlaceNetOptions net;
  int input_size = 200;            // square input side, pixels
  std::string kind = "teacher";    // run-file kind: teacher | stun
  std::string loss;                // teacher loss the model (or its teacher) used
  std::string source;              // "stun-checkpoint", "torch.save (STUN layout)", ...
  nlohmann::ordered_json sidecar;  // the sidecar of an own checkpoint (else empty)
  int64_t dim = 0;                 // D of mu
  int64_t sigma_dim = 0;           // Ds of sigma^2 (0: deterministic)
};

// The image sizes a checkpoint's sidecar may give (input_size): a size
// outside them is a damaged or foreign sidecar, refused before a batch of
// that size is allocated.
inline constexpr int64_t kMinInputSize = 16;
inline constexpr int64_t kMaxInputSize = 2048;

// A loaded model: a PlaceNet (own checkpoints and torch.save files, which can
// be trained further) or a TorchScript module (embedding only).
struct LoadedModel {
  PlaceNet net{nullptr};                       // null for a TorchScript model
  std::shared_ptr<torch::jit::Module> script;  // set for a TorchScript model
  ModelInfo info;
};

// Recognises and loads `path`. `default_input_size` applies to files that do
// not record one (PyTorch files): the paper's 200 px. A TorchScript archive
// (torch.jit.save) is run once on a blank image of that size to learn what
// its forward returns: a tensor mu [B, D], or a tuple (mu [B, D], sigma_sq
// [B, Ds]) with Ds = D or 1; anything else is an error naming the file. Throws StunError naming
// the file and, for a network that matches nothing, the first mismatched key
// and shapes against the closest known architecture.
LoadedModel load_model(const std::filesystem::path& path, int default_input_size = 200);

// Copies a state (name -> tensor) into `net`. Every state name of the net must
// be present with the same shape; throws StunError naming the first key that
// is missing, unexpected or of another shape (`what` names the file).
// The PlaceNet of `model`; throws StunError naming `what` when the model is
// a TorchScript module (which can be embedded, not trained).
PlaceNet trainable_net(const LoadedModel& model, const std::string& what);

void assign_state(PlaceNet& net, const std::vector<std::pair<std::string, torch::Tensor>>& state,
                  const std::string& what);

// Saves the net with torch::save and writes `<path>.json` (the sidecar:
// architecture, input size, kind, loss, plus `extra`), both atomically.
void save_model(PlaceNet& net, const ModelInfo& info, const std::filesystem::path& path,
                const nlohmann::ordered_json& extra = {});

// What `save` writes to a stream, as bytes; a LibTorch error becomes a
// StunError naming `path` (the file the bytes are meant for).
std::string serialize_to_bytes(const std::filesystem::path& path,
                               const std::function<void(std::ostream&)>& save);

// Path of the sidecar of a checkpoint.
std::filesystem::path sidecar_path(const std::filesystem::path& checkpoint);

// A sidecar's text as JSON, with everything nested deeper than
// kSidecarDepth levels dropped (an empty container stays in its place): no
// sidecar this project writes is deeper than 4, and a deeper one, crafted or
// damaged, would make every later copy and dump of it recurse that deep.
constexpr int kSidecarDepth = 64;
nlohmann::ordered_json parse_sidecar(const std::string& text);

}  // namespace stun
