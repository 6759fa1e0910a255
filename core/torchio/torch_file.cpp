#include "core/torchio/torch_file.h"

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <unordered_map>

#include "core/torchio/pickle.h"
#include "core/torchio/reader.h"
#include "core/torchio/tensors.h"
#include "core/torchio/zip.h"
#include "core/util/error.h"

namespace stun {
namespace {

namespace fs = std::filesystem;
using namespace torchio;

// Shortest decimal text that reads back as the same double.
std::string float_text(double v) {
  char buf[32];
  for (int precision = 1; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof buf, "%.*g", precision, v);
    if (std::strtod(buf, nullptr) == v) break;
  }
  return buf;
}

std::optional<std::string> scalar_text(const Obj* o) {
  switch (o->kind) {
    case Kind::Int:
      return std::to_string(o->i);
    case Kind::Bool:
      return std::string(o->i ? "true" : "false");
    case Kind::Float:
      return float_text(o->f);
    case Kind::String:
      return o->s;
    default:
      return std::nullopt;
  }
}

// Dict entries with Python's semantics: a repeated key keeps its first
// position and takes the last value.
std::vector<std::pair<const Obj*, const Obj*>> dict_entries(const Obj* dict) {
  std::vector<std::pair<const Obj*, const Obj*>> out;
  std::unordered_map<std::string, size_t> seen;
  for (size_t k = 0; k + 1 < dict->items.size(); k += 2) {
    const Obj* key = dict->items[k];
    const Obj* value = dict->items[k + 1];
    if (key->kind == Kind::String) {
      const auto [it, inserted] = seen.emplace(key->s, out.size());
      if (!inserted) {
        out[it->second].second = value;
        continue;
      }
    }
    out.emplace_back(key, value);
  }
  return out;
}

void check_not_legacy(InputFile& file) {
  const uint64_t size = file.size();
  if (size == 0) fail("the file is empty");
  std::array<uint8_t, 14> head{};
  file.read(0, head.data(), std::min<uint64_t>(size, head.size()));
  if (size >= 4 && le32(head.data()) == 0x04034b50u) return;
  static const uint8_t legacy_magic[] = {0x8a, 0x0a, 0x6c, 0xfc, 0x9c, 0x46,
                                         0xf9, 0x20, 0x6a, 0xa8, 0x50, 0x19};
  if (size >= 14 && head[0] == 0x80 && std::memcmp(&head[2], legacy_magic, 12) == 0)
    fail(
        "a legacy (non-zip) PyTorch file, written by torch.save with "
        "_use_new_zipfile_serialization=False; re-save it with a newer PyTorch");
  if (head[0] == 0x80) fail("a plain Python pickle, not a torch.save zip archive (PyTorch >= 1.6)");
  if (size >= 262) {
    char ustar[5];
    file.read(257, ustar, 5);
    if (std::memcmp(ustar, "ustar", 5) == 0)
      fail("an old tar-format torch.save file; re-save it with a newer PyTorch");
  }
  if (size >= 22 && le32(head.data()) == 0x06054b50u)
    fail("an empty zip archive, not a torch.save file");
  fail("not a zip archive: torch.save files (PyTorch >= 1.6) are zip archives");
}

// The archive's `<name>/` prefix, from its `<name>/data.pkl` record.
std::string archive_prefix(const ZipArchive& zip) {
  for (const ZipEntry& e : zip.entries()) {
    const std::string suffix = "/data.pkl";
    if (e.name.size() > suffix.size() &&
        e.name.compare(e.name.size() - suffix.size(), suffix.size(), suffix) == 0 &&
        e.name.find('/') == e.name.size() - suffix.size())
      return e.name.substr(0, e.name.size() - suffix.size() + 1);
  }
  std::string names;
  for (size_t k = 0; k < zip.entries().size() && k < 5; ++k)
    names += (k ? ", " : "") + zip.entries()[k].name;
  fail("a zip archive but not a torch.save file: no '<name>/data.pkl' record" +
       (names.empty() ? std::string(" (the archive is empty)") : " (it holds " + names + ")"));
}

// Whether the archive is a TorchScript module (torch.jit.save): it has a
// constants.pkl record or code/ folder beside data.pkl.
bool is_torchscript_archive(const ZipArchive& zip, const std::string& prefix) {
  if (zip.find(prefix + "constants.pkl")) return true;
  for (const ZipEntry& e : zip.entries())
    if (e.name.compare(0, prefix.size() + 5, prefix + "code/") == 0) return true;
  return false;
}

TorchFile read_archive(InputFile& file) {
  check_not_legacy(file);
  ZipArchive zip(file);
  const std::string prefix = archive_prefix(zip);
  if (is_torchscript_archive(zip, prefix))
    fail("a TorchScript archive (torch.jit.save), not a torch.save file");
  if (const ZipEntry* order = zip.find(prefix + "byteorder")) {
    if (order->size > 16) fail("the byteorder record is malformed");
    const std::vector<uint8_t> bytes = zip.read(*order);
    const std::string text(bytes.begin(), bytes.end());
    if (text != "little")
      fail("stored with byte order '" + text + "'; only little-endian files are supported");
  }

  const ZipEntry* pkl = zip.find(prefix + "data.pkl");
  if (pkl->size > kMaxPickleBytes)
    fail("data.pkl is " + std::to_string(pkl->size) + " bytes, more than this reader allows");
  const std::vector<uint8_t> pickle = zip.read(*pkl);
  PickleMachine vm(pickle.data(), pickle.size(), zip, prefix);
  const Obj* root = vm.run();
  if (root->kind != Kind::Dict)
    fail("the file holds " + describe(root) + ", not a state_dict or a checkpoint dict");

  TorchFile out;
  const auto top = dict_entries(root);
  const Obj* state_dict = nullptr;
  for (const auto& [key, value] : top) {
    if (key->kind != Kind::String) continue;
    if (key->s == "state_dict") state_dict = value;
    if (auto text = scalar_text(value)) out.meta[key->s] = *text;
  }

  std::vector<std::pair<std::string, const TensorRef*>> chosen;
  if (state_dict) {
    if (state_dict->kind != Kind::Dict)
      fail("the 'state_dict' entry is " + describe(state_dict) + ", not a dict");
    for (const auto& [key, value] : dict_entries(state_dict)) {
      if (key->kind != Kind::String) fail("state_dict has a key that is " + describe(key));
      if (value->kind != Kind::Tensor)
        fail("state_dict entry '" + key->s + "' is " + describe(value) + ", not a tensor");
      chosen.emplace_back(key->s, &vm.tensors()[size_t(value->i)]);
    }
  } else {
    for (const auto& [key, value] : top)
      if (key->kind == Kind::String && value->kind == Kind::Tensor)
        chosen.emplace_back(key->s, &vm.tensors()[size_t(value->i)]);
    if (chosen.empty()) {
      std::string keys;
      for (size_t k = 0; k < top.size() && k < 8; ++k)
        keys += (k ? ", " : "") + (top[k].first->kind == Kind::String ? "'" + top[k].first->s + "'"
                                                                      : describe(top[k].first));
      fail("holds no tensors and no 'state_dict' entry (top-level keys: " +
           (keys.empty() ? std::string("none") : keys) + ")");
    }
  }

  TensorBuilder builder(zip, vm);
  for (const auto& entry : chosen) builder.count_use(*entry.second);
  out.tensors.reserve(chosen.size());
  for (const auto& [key, ref] : chosen) out.tensors.push_back({key, builder.build(*ref, key)});
  return out;
}

}  // namespace

void check_torchscript_file(const std::filesystem::path& path) {
  const std::string name = path.string();
  try {
    InputFile file(path);
    check_not_legacy(file);
    ZipArchive zip(file);
    const std::string prefix = archive_prefix(zip);
    // data.pkl holds the module's parameters and buffers, constants.pkl the
    // tensors its code uses; each refers to its own folder of records.
    const std::pair<const char*, const char*> pickles[] = {{"data.pkl", "data/"},
                                                           {"constants.pkl", "constants/"}};
    for (const auto& [pkl_name, folder] : pickles) {
      const ZipEntry* pkl = zip.find(prefix + pkl_name);
      if (!pkl) continue;
      if (pkl->size > kMaxPickleBytes)
        fail(std::string(pkl_name) + " is " + std::to_string(pkl->size) +
             " bytes, more than this reader allows");
      const std::vector<uint8_t> pickle = zip.read(*pkl);
      PickleMachine vm(pickle.data(), pickle.size(), zip, prefix);
      vm.set_storage_folder(folder);
      vm.run();  // every storage's record is checked against its declared size
      for (size_t i = 0; i < vm.tensors().size(); ++i) {
        const TensorRef& t = vm.tensors()[i];
        check_view(t, vm.storages()[size_t(t.storage)],
                   std::string("tensor ") + std::to_string(i + 1) + " of " + pkl_name);
      }
      for (const StorageRef& st : vm.storages()) zip.validate(*st.record);
    }
    // Every record's CRC: LibTorch does not check them, and a flipped byte
    // in the archive's code/ would run as a different program.
    for (const ZipEntry& e : zip.entries()) (void)zip.read(e);
  } catch (const Malformed& e) {
    throw StunError(name + ": damaged TorchScript archive: " + e.message);
  } catch (const std::bad_alloc&) {
    throw StunError(name + ": damaged TorchScript archive (it declares sizes beyond memory)");
  }
}

bool is_torchscript_file(const std::filesystem::path& path) {
  try {
    InputFile file(path);
    check_not_legacy(file);
    ZipArchive zip(file);
    return is_torchscript_archive(zip, archive_prefix(zip));
  } catch (...) {
    return false;
  }
}

TorchFile read_torch_file(const std::filesystem::path& path) {
  const std::string name = path.string();
  try {
    InputFile file(path);
    return read_archive(file);
  } catch (const Malformed& e) {
    throw StunError(name + ": " + e.message);
  } catch (const std::bad_alloc&) {
    throw StunError(name + ": out of memory while reading the file");
  } catch (const std::length_error&) {
    throw StunError(name + ": a size in the file is too large");
  } catch (const c10::Error& e) {
    throw StunError(name + ": cannot rebuild a tensor: " + e.what_without_backtrace());
  }
}

}  // namespace stun
