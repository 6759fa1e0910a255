#include "core/train/model_file.h"

#include <algorithm>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>

#include "core/model/device.h"
#include "core/torchio/torch_file.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/json_text.h"

namespace stun {
namespace fs = std::filesystem;
namespace {

std::string shape_of(const torch::Tensor& t) {
  std::string s = "[";
  for (int64_t i = 0; i < t.dim(); ++i) s += (i ? ", " : "") + std::to_string(t.size(i));
  return s + "]";
}

// name -> tensor of every parameter and buffer of the net, in state order.
std::vector<std::pair<std::string, torch::Tensor>> net_state(PlaceNet& net) {
  std::vector<std::pair<std::string, torch::Tensor>> out;
  for (const auto& p : net->named_parameters(true)) out.emplace_back(p.key(), p.value());
  for (const auto& b : net->named_buffers(true)) out.emplace_back(b.key(), b.value());
  return out;
}

// First disagreement between a net's state and a file's, or "" when none.
std::string first_mismatch(PlaceNet& net, const std::map<std::string, torch::Tensor>& file_state) {
  const auto mine = net_state(net);
  for (const auto& [name, t] : mine) {
    auto it = file_state.find(name);
    if (it == file_state.end()) return "key '" + name + "' " + shape_of(t) + " is missing";
    if (it->second.sizes() != t.sizes()) {
      return "key '" + name + "' has shape " + shape_of(it->second) + ", expected " + shape_of(t);
    }
  }
  std::set<std::string> names;
  for (const auto& [name, t] : mine) names.insert(name);
  for (const auto& [name, t] : file_state) {
    if (!names.count(name)) return "unexpected key '" + name + "' " + shape_of(t);
  }
  return "";
}

// Keys of a PyTorch state in our naming: STUN layout kept, torchvision
// resnet keys mapped, "module." prefixes (DataParallel) dropped, the
// classifier and num_batches_tracked counters (not in LibTorch's
// BatchNorm state when untracked) kept only if the net has them.
std::map<std::string, torch::Tensor> to_stun_names(const TorchFile& f) {
  std::map<std::string, torch::Tensor> out;
  for (const auto& e : f.tensors) {
    std::string key = e.key;
    if (key.rfind("module.", 0) == 0) key = key.substr(7);
    if (key.rfind("backbone.", 0) != 0 && key.rfind("var_head.", 0) != 0) {
      auto mapped = stun_name_from_torchvision(key);
      if (!mapped) continue;  // fc.* and other heads have no counterpart
      key = *mapped;
    }
    out[key] = e.tensor;
  }
  return out;
}

}  // namespace

fs::path sidecar_path(const fs::path& checkpoint) {
  return fs::path(checkpoint.string() + ".json");
}

nlohmann::ordered_json parse_sidecar(const std::string& text) {
  return nlohmann::ordered_json::parse(
      text, [](int depth, nlohmann::ordered_json::parse_event_t, nlohmann::ordered_json&) {
        return depth <= kSidecarDepth;
      });
}

void assign_state(PlaceNet& net, const std::vector<std::pair<std::string, torch::Tensor>>& state,
                  const std::string& what) {
  std::map<std::string, torch::Tensor> file_state(state.begin(), state.end());
  // LibTorch's BatchNorm keeps num_batches_tracked; a file without it is fine.
  for (const auto& [name, t] : net_state(net)) {
    if (name.size() > 20 && name.rfind("num_batches_tracked") == name.size() - 19 &&
        !file_state.count(name)) {
      file_state[name] = t.clone();
    }
  }
  const std::string mismatch = first_mismatch(net, file_state);
  if (!mismatch.empty()) throw StunError(what + ": " + mismatch);
  torch::NoGradGuard no_grad;
  for (auto& [name, t] : net_state(net)) t.copy_(file_state.at(name).to(t.dtype()));
  if (net->options().freeze_bn_affine) freeze_batchnorm_affine(*net);
}

namespace {

// Loads a TorchScript archive and learns its output layout from one forward
// pass on a blank image.
LoadedModel load_torchscript(const fs::path& path, int input_size) {
  LoadedModel out;
  check_torchscript_file(path);
  try {
    out.script = std::make_shared<torch::jit::Module>(
        torch::jit::load(path.string(), torch::Device(torch::kCPU)));
  } catch (const c10::Error& e) {
    throw StunError(path.string() + ": cannot load the TorchScript model: " +
                    std::string(e.what_without_backtrace()).substr(0, 300));
  } catch (const std::exception& e) {  // the TorchScript compiler's ErrorReport
    throw StunError(path.string() + ": cannot load the TorchScript model (damaged code?): " +
                    std::string(e.what()).substr(0, 300));
  }
  out.script->eval();
  c10::IValue result;
  try {
    c10::InferenceMode guard;
    result = out.script->forward({torch::zeros({1, 3, input_size, input_size})});
  } catch (const std::exception& e) {
    throw StunError(path.string() + ": the TorchScript model fails on a [1, 3, " +
                    std::to_string(input_size) + ", " + std::to_string(input_size) +
                    "] image (give --input-size?): " + std::string(e.what()).substr(0, 300));
  }
  auto is_matrix = [](const c10::IValue& v) {
    return v.isTensor() && v.toTensor().dim() == 2 && v.toTensor().size(0) == 1 &&
           v.toTensor().is_floating_point();
  };
  const std::string expected =
      "; expected a tensor mu [B, D] or a tuple (mu [B, D], sigma_sq [B, D or 1])";
  if (is_matrix(result)) {
    out.info.dim = result.toTensor().size(1);
  } else if (result.isTuple() && result.toTupleRef().elements().size() == 2 &&
             is_matrix(result.toTupleRef().elements()[0]) &&
             is_matrix(result.toTupleRef().elements()[1])) {
    out.info.dim = result.toTupleRef().elements()[0].toTensor().size(1);
    out.info.sigma_dim = result.toTupleRef().elements()[1].toTensor().size(1);
    if (out.info.sigma_dim != out.info.dim && out.info.sigma_dim != 1) {
      throw StunError(path.string() + ": the TorchScript model returns sigma_sq with " +
                      std::to_string(out.info.sigma_dim) +
                      " columns for D = " + std::to_string(out.info.dim) + expected);
    }
  } else {
    throw StunError(path.string() + ": the TorchScript model's forward returns " +
                    result.tagKind() + expected);
  }
  out.info.input_size = input_size;
  out.info.kind = out.info.sigma_dim > 0 ? "stun" : "teacher";
  out.info.source = "TorchScript";
  return out;
}

void fill_dims(LoadedModel& m) {
  m.net->eval();  // loaded for inference; training code switches to train() itself
  m.info.dim = m.net->dim();
  m.info.sigma_dim = m.net->sigma_dim();
}

}  // namespace

PlaceNet trainable_net(const LoadedModel& model, const std::string& what) {
  if (!model.net) {
    throw StunError(what + ": is a TorchScript model, which can be embedded but not trained; " +
                    "give a checkpoint of this tool or a torch.save state_dict");
  }
  return model.net;
}

namespace {

LoadedModel load_model_on_cpu(const fs::path& path, int default_input_size);

}  // namespace

// Every loaded model, whatever its file, ends on the compute device.
LoadedModel load_model(const fs::path& path, int default_input_size) {
  LoadedModel m = load_model_on_cpu(path, default_input_size);
  const torch::Device device = compute_device();
  if (m.net) m.net->to(device);
  if (m.script) m.script->to(device);
  return m;
}

namespace {

// Parses and checks an own checkpoint's sidecar, filling `info` from it; returns the sidecar.
nlohmann::ordered_json read_checkpoint_sidecar(const fs::path& side, ModelInfo& info) {
  nlohmann::ordered_json j;
  try {
    j = parse_sidecar(read_text_file(side));
    // What the sidecar claims is checked before anything is built from it:
    // a damaged or foreign sidecar must not size an allocation.
    if (j.contains("format") && j.at("format") != "stun-checkpoint")
      throw StunError(side.string() + ": format is " + json_text(j.at("format")) +
                      ", expected \"stun-checkpoint\"");
    if (j.contains("version") &&
        !(j.at("version").is_number_integer() && j.at("version").get<int64_t>() == 1))
      throw StunError(side.string() + ": version " + json_text(j.at("version")) +
                      " is not one this tool reads (1)");
    info.net.arch = backbone_arch_from_string(j.at("arch").get<std::string>());
    info.net.has_variance = j.at("has_variance").get<bool>();
    const nlohmann::ordered_json& size = j.at("input_size");
    if (!size.is_number_integer() || size.get<int64_t>() < kMinInputSize ||
        size.get<int64_t>() > kMaxInputSize)
      throw StunError(side.string() + ": input_size is " + json_text(size) +
                      ", expected an integer " + std::to_string(kMinInputSize) + ".." +
                      std::to_string(kMaxInputSize));
    info.input_size = size.get<int>();
    const int64_t d = embedding_dim(info.net.arch);
    if (j.contains("embedding_dim") &&
        !(j.at("embedding_dim").is_number_integer() && j.at("embedding_dim").get<int64_t>() == d))
      throw StunError(side.string() + ": embedding_dim is " + json_text(j.at("embedding_dim")) +
                      ", but the " + j.at("arch").get<std::string>() +
                      " network has D = " + std::to_string(d));
    info.kind = j.value("kind", info.net.has_variance ? "stun" : "teacher");
    static const std::set<std::string> kinds = {"stun", "teacher", "mc_dropout", "pfe", "btl"};
    if (!kinds.count(info.kind))
      throw StunError(side.string() + ": kind '" + info.kind +
                      "' is not one of stun, teacher, mc_dropout, pfe, btl");
    info.loss = j.value("loss", "");
    const std::string act = j.value("variance_activation", "sigmoid");
    if (act == "identity") info.net.variance_activation = VarianceActivation::kIdentity;
    if (act == "softplus") info.net.variance_activation = VarianceActivation::kSoftplus;
    info.net.variance_dim = j.value("variance_dim", int64_t(0));
    if (info.net.variance_dim < 0 || info.net.variance_dim > d)
      throw StunError(side.string() + ": variance_dim is " + std::to_string(info.net.variance_dim) +
                      ", expected 0.." + std::to_string(d));
    info.net.dropout_p = j.value("dropout_p", 0.0);
    if (info.net.dropout_p < 0 || info.net.dropout_p >= 1)
      throw StunError(side.string() + ": dropout_p must be in [0, 1)");
  } catch (const nlohmann::json::exception& e) {
    throw StunError(side.string() + ": not a valid checkpoint sidecar: " + e.what());
  }
  return j;
}

// Refuses a sidecar that records another checkpoint size than the file's.
void check_checkpoint_bytes(const fs::path& path, const fs::path& side,
                            const nlohmann::ordered_json& j) {
  if (!j.contains("checkpoint_bytes")) return;
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (!j.at("checkpoint_bytes").is_number_unsigned() ||
      j.at("checkpoint_bytes").get<uint64_t>() != uint64_t(size))
    throw StunError(side.string() + ": records a checkpoint of " +
                    json_text(j.at("checkpoint_bytes")) + " bytes, but " + path.string() + " has " +
                    std::to_string(size) +
                    ": the two do not belong together (an interrupted write, or a file "
                    "copied over the other)");
}

// Reads an own checkpoint's weights into `net`, built as its sidecar says.
void read_checkpoint_weights(PlaceNet& net, const fs::path& path) {
  check_torchscript_file(path);  // LibTorch's archive: its records before LibTorch reads them
  try {
    torch::load(net, path.string(), torch::Device(torch::kCPU));
  } catch (const c10::Error& e) {
    throw StunError(path.string() +
                    ": cannot read the checkpoint (damaged, or written for another "
                    "architecture than its sidecar says): " +
                    std::string(e.what_without_backtrace()).substr(0, 300));
  } catch (const std::exception& e) {  // the TorchScript compiler's ErrorReport
    throw StunError(path.string() + ": cannot read the checkpoint (damaged code?): " +
                    std::string(e.what()).substr(0, 300));
  }
  // The trainers save their nets in channels-last layout; a loaded net
  // starts in the ordinary one whatever the file holds, so that a resumed
  // run computes what the uninterrupted one did before its trainer
  // converted the net (the values are the same either way).
  torch::NoGradGuard no_grad;
  for (auto& p : net->parameters())
    if (!p.is_contiguous()) p.set_data(p.contiguous());
}

// Loads the project's own checkpoint: its sidecar, the network it describes, the weights.
LoadedModel load_own_checkpoint(const fs::path& path, const fs::path& side) {
  LoadedModel out;
  nlohmann::ordered_json j = read_checkpoint_sidecar(side, out.info);
  check_checkpoint_bytes(path, side, j);
  out.info.sidecar = std::move(j);
  out.info.source = "stun-checkpoint";
  out.net = PlaceNet(out.info.net);
  read_checkpoint_weights(out.net, path);
  if (out.info.net.freeze_bn_affine) freeze_batchnorm_affine(*out.net);
  fill_dims(out);
  return out;
}

// The file's state completed for one candidate net (GeM exponent, BatchNorm counters).
std::map<std::string, torch::Tensor> candidate_state(
    const std::map<std::string, torch::Tensor>& state, PlaceNet& net, const PlaceNetOptions& o,
    bool stun_layout) {
  std::map<std::string, torch::Tensor> candidate = state;
  // A torchvision file has no GeM exponent: start it at 3 as the method says.
  if (!stun_layout && !candidate.count("backbone.8.p")) {
    candidate["backbone.8.p"] = torch::full({1}, o.gem_p);
  }
  for (const auto& [name, t] : net_state(net)) {
    if (name.find("num_batches_tracked") != std::string::npos && !candidate.count(name)) {
      candidate[name] = t.clone();
    }
  }
  return candidate;
}

// Loads a torch.save file into the first candidate net it matches, else names the closest.
LoadedModel load_torch_save(const fs::path& path, int default_input_size) {
  const TorchFile f = read_torch_file(path);
  const auto state = to_stun_names(f);
  if (state.empty()) throw StunError(path.string() + ": holds no tensors of a known network");
  const bool stun_layout = std::any_of(f.tensors.begin(), f.tensors.end(), [](const auto& e) {
    return e.key.rfind("backbone.", 0) == 0 || e.key.rfind("module.backbone.", 0) == 0;
  });
  std::string closest;
  size_t closest_score = 0;
  for (BackboneArch arch :
       {BackboneArch::kResNet50, BackboneArch::kResNet18, BackboneArch::kSmall}) {
    for (bool var : {true, false}) {
      PlaceNetOptions o;
      o.arch = arch;
      o.has_variance = var;
      PlaceNet net(o);
      const std::map<std::string, torch::Tensor> candidate =
          candidate_state(state, net, o, stun_layout);
      const std::string mismatch = first_mismatch(net, candidate);
      if (mismatch.empty()) {
        LoadedModel out;
        assign_state(net, {candidate.begin(), candidate.end()}, path.string());
        out.net = net;
        out.info.net = o;
        out.info.input_size = default_input_size;
        out.info.kind = var ? "stun" : "teacher";
        out.info.source =
            stun_layout ? "torch.save (STUN layout)" : "torch.save (torchvision resnet)";
        fill_dims(out);
        return out;
      }
      // The closest candidate shares the most names with the file.
      size_t score = 0;
      for (const auto& [name, t] : net_state(net)) score += candidate.count(name);
      if (score > closest_score) {
        closest_score = score;
        closest = to_string(arch) + (var ? " student" : " teacher") + ": " + mismatch;
      }
    }
  }
  throw StunError(path.string() + ": not a network this tool knows (closest, " + closest + ")");
}

LoadedModel load_model_on_cpu(const fs::path& path, int default_input_size) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw StunError(path.string() + ": model file not found");
  const fs::path side = sidecar_path(path);
  // The project's own checkpoint.
  if (fs::is_regular_file(side, ec)) return load_own_checkpoint(path, side);

  // LibTorch's own torch::save archives are TorchScript archives too: the
  // sidecar (above) tells this project's checkpoints apart.
  if (is_torchscript_file(path)) return load_torchscript(path, default_input_size);

  // A PyTorch torch.save file: recognise the network from its state.
  return load_torch_save(path, default_input_size);
}

}  // namespace

void save_model(PlaceNet& net, const ModelInfo& info, const fs::path& path,
                const nlohmann::ordered_json& extra) {
  nlohmann::ordered_json j;
  j["format"] = "stun-checkpoint";
  j["version"] = 1;
  j["arch"] = to_string(info.net.arch);
  j["has_variance"] = info.net.has_variance;
  switch (info.net.variance_activation) {
    case VarianceActivation::kSigmoid:
      j["variance_activation"] = "sigmoid";
      break;
    case VarianceActivation::kIdentity:
      j["variance_activation"] = "identity";
      break;
    case VarianceActivation::kSoftplus:
      j["variance_activation"] = "softplus";
      break;
  }
  if (info.net.variance_dim > 0) j["variance_dim"] = info.net.variance_dim;
  if (info.net.dropout_p > 0) j["dropout_p"] = info.net.dropout_p;
  j["embedding_dim"] = embedding_dim(info.net.arch);
  j["input_size"] = info.input_size;
  j["kind"] = info.kind;
  j["loss"] = info.loss;
  for (const auto& [k, v] : extra.items()) j[k] = v;
  // Serialised in memory first: LibTorch finishes its archive in a
  // destructor, where a failed write would terminate the process. Then the
  // checkpoint and its sidecar are written as one step, the sidecar
  // recording the checkpoint's size so that a pair that does not belong
  // together is recognised.
  const std::string bytes =
      serialize_to_bytes(path, [&](std::ostream& out) { torch::save(net, out); });
  j["checkpoint_bytes"] = bytes.size();
  write_files_atomically({{path, bytes}, {sidecar_path(path), json_text(j, 2) + "\n"}});
}

std::string serialize_to_bytes(const fs::path& path,
                               const std::function<void(std::ostream&)>& save) {
  std::ostringstream out;
  try {
    save(out);
  } catch (const c10::Error& e) {
    throw StunError(path.string() + ": cannot serialise: " + e.what_without_backtrace());
  } catch (const std::exception& e) {
    throw StunError(path.string() + ": cannot serialise: " + e.what());
  }
  if (!out) throw StunError(path.string() + ": cannot serialise (out of memory?)");
  return std::move(out).str();
}

}  // namespace stun
