#pragma once
// Reader for PyTorch `torch.save` files in the zip format (PyTorch >= 1.6),
// written for this project because LibTorch 1.13's `torch::pickle_load` aborts
// on an OrderedDict (docs/formats.md, "PyTorch and TorchScript files").
//
// A torch.save file is a zip archive `<name>/data.pkl` + `<name>/data/<key>`:
// the pickle (protocol 2) describes the object and refers to tensor storages by
// key; each storage is a stored (uncompressed) record of raw little-endian
// elements. Only the subset of pickle that torch.save emits for state dicts and
// checkpoints is understood; the pickle is interpreted, never executed, and
// every length, index and count is checked against the file before use, so a
// malformed file gives a StunError, never a crash or an unbounded allocation.

#include <ATen/ATen.h>

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace stun {

// One named tensor of a state dict: contiguous, owned, requires_grad off.
struct TorchFileEntry {
  std::string key;
  at::Tensor tensor;
};

// The contents of a torch.save file. `tensors` are in the file's order;
// `meta` holds the top-level scalar entries (ints, floats, strings, bools) as
// text: "epoch" -> "12", "lr" -> "0.001", "arch" -> "resnet50", "x" -> "true".
struct TorchFile {
  std::vector<TorchFileEntry> tensors;
  std::map<std::string, std::string> meta;
};

// Reads a torch.save zip file holding a state dict (an OrderedDict or dict of
// str -> Tensor), or a dict with a "state_dict" entry, as the released STUN
// checkpoints `ckpt.pth.tar` (epoch, step, state_dict, optimizer, scheduler):
// then only state_dict's tensors are returned and the other entries are
// skipped. Supported dtypes: float32, float64, float16, bfloat16, int64, int32,
// int16, int8, uint8, bool. Throws StunError naming the file and the problem on
// anything malformed or unsupported (legacy non-zip torch.save files included).
TorchFile read_torch_file(const std::filesystem::path& path);

// Whether `path` is a TorchScript archive (torch.jit.save): a zip archive
// with a code/ folder or constants.pkl record. False for anything else,
// unreadable files included; never throws.
bool is_torchscript_file(const std::filesystem::path& path);

// Checks a TorchScript archive (torch.jit.save, and LibTorch's torch::save)
// before LibTorch loads it: every tensor storage of data.pkl and
// constants.pkl must be a record of exactly its declared size, and every
// tensor's view must lie inside its storage. LibTorch sizes a storage by the
// pickle's count, not by its record, so a record cut short would be read
// past its end. Throws StunError naming the file.
void check_torchscript_file(const std::filesystem::path& path);

}  // namespace stun
