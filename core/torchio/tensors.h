#pragma once
// Tensors of a torch.save file (internal to core/torchio): each storage read
// once, each tensor checked against its storage and returned contiguous.

#include <ATen/ATen.h>

#include <map>
#include <string>
#include <vector>

#include "core/torchio/pickle.h"

namespace stun::torchio {

// Tensors: storages read once, each tensor a contiguous copy it owns.

inline std::string shape_text(const std::vector<int64_t>& v) {
  std::string out = "[";
  for (size_t k = 0; k < v.size(); ++k) out += (k ? ", " : "") + std::to_string(v[k]);
  return out + "]";
}

// Checks that a tensor's view (size, stride, offset) lies inside its
// storage; returns its element count. Fails naming `what`.
inline int64_t check_view(const TensorRef& t, const StorageRef& s, const std::string& what) {
  int64_t numel = 1;
  int64_t last = t.offset;  // largest element index the view touches
  if (t.offset < 0) fail(what + " has a negative storage offset");
  for (size_t k = 0; k < t.size.size(); ++k) {
    if (t.size[k] < 0 || t.stride[k] < 0)
      fail(what + " has a negative size or stride: size " + shape_text(t.size) + ", stride " +
           shape_text(t.stride));
    if (t.size[k] > 0 && numel > std::numeric_limits<int64_t>::max() / t.size[k])
      fail(what + " has an impossibly large size " + shape_text(t.size));
    numel *= t.size[k];
  }
  if (numel > 0) {
    for (size_t k = 0; k < t.size.size(); ++k) {
      const int64_t span = t.size[k] - 1;
      if (span > 0 && t.stride[k] > (std::numeric_limits<int64_t>::max() - last) / span)
        fail(what + " has an impossibly large stride " + shape_text(t.stride));
      last += span * t.stride[k];
    }
    if (last >= s.numel)
      fail(what + " (size " + shape_text(t.size) + ", stride " + shape_text(t.stride) +
           ", offset " + std::to_string(t.offset) + ") needs " + std::to_string(last + 1) +
           " elements but its storage '" + s.key + "' holds " + std::to_string(s.numel));
    if (numel > s.numel && numel > kMaxExpandedElements)
      fail(what + " expands its storage to " + std::to_string(numel) +
           " elements, more than this reader allows");
  }
  return numel;
}

inline at::ScalarType scalar_type(StorageType t) {
  switch (t) {
    case StorageType::Float:
      return at::kFloat;
    case StorageType::Double:
      return at::kDouble;
    case StorageType::Half:
      return at::kHalf;
    case StorageType::BFloat16:
      return at::kBFloat16;
    case StorageType::Long:
      return at::kLong;
    case StorageType::Int:
      return at::kInt;
    case StorageType::Short:
      return at::kShort;
    case StorageType::Char:
      return at::kChar;
    case StorageType::Byte:
      return at::kByte;
    case StorageType::Bool:
      return at::kBool;
  }
  return at::kFloat;
}

class TensorBuilder {
 public:
  TensorBuilder(ZipArchive& zip, const PickleMachine& vm) : zip_(zip), vm_(vm) {}

  // How many returned tensors use each storage: a storage used once, in full
  // and in order, becomes the tensor itself without a copy.
  void count_use(const TensorRef& t) { ++uses_[t.storage]; }

  at::Tensor build(const TensorRef& t, const std::string& key) {
    const StorageRef& s = vm_.storages()[size_t(t.storage)];
    const std::string what = "tensor '" + key + "'";
    if (!s.dtype)
      fail(what + " has unsupported dtype (" + s.type_name +
           "); supported: float32, float64, float16, bfloat16, int64, int32, int16, int8, "
           "uint8, bool");
    const int64_t numel = check_view(t, s, what);
    const auto options = at::TensorOptions().dtype(scalar_type(*s.dtype));
    if (numel == 0) return at::empty(t.size, options);
    at::Tensor storage = load(t.storage);
    const bool whole = t.offset == 0 && numel == s.numel && is_row_major(t);
    if (whole && uses_[t.storage] == 1) return storage.view(t.size);
    at::Tensor out = at::empty(t.size, options);
    out.copy_(storage.as_strided(t.size, t.stride, t.offset));
    return out;
  }

 private:
  static bool is_row_major(const TensorRef& t) {
    int64_t expected = 1;
    for (size_t k = t.size.size(); k-- > 0;) {
      if (t.size[k] != 1 && t.stride[k] != expected) return false;
      expected *= t.size[k];
    }
    return true;
  }

  at::Tensor load(int64_t index) {
    const auto it = loaded_.find(index);
    if (it != loaded_.end()) return it->second;
    const StorageRef& s = vm_.storages()[size_t(index)];
    zip_.validate(*s.record);
    at::Tensor buf = at::empty({s.numel}, at::TensorOptions().dtype(scalar_type(*s.dtype)));
    uint8_t* bytes = static_cast<uint8_t*>(buf.data_ptr());
    zip_.read(*s.record, bytes);
    if (*s.dtype == StorageType::Bool) {
      for (int64_t k = 0; k < s.numel; ++k)
        if (bytes[k] > 1) fail("bool storage '" + s.key + "' holds a byte other than 0 or 1");
    }
    loaded_.emplace(index, buf);
    return buf;
  }

  ZipArchive& zip_;
  const PickleMachine& vm_;
  std::map<int64_t, int> uses_;
  std::map<int64_t, at::Tensor> loaded_;
};

}  // namespace stun::torchio
