#include "core/torchio/numpy_pickle.h"

#include <new>
#include <stdexcept>

#include "core/torchio/pickle.h"
#include "core/torchio/reader.h"
#include "core/util/error.h"

namespace stun {
namespace {

using namespace torchio;

// Object arrays of arrays of arrays... are refused beyond this depth.
constexpr int kMaxObjectDepth = 4;
// A pickle stream larger than this is not a result file.
constexpr uint64_t kMaxStreamBytes = uint64_t(64) << 30;

int64_t item_size(const std::string& dtype) {
  // "<f4" -> 4; "|b1" -> 1; "<c16" -> 16.
  if (dtype.size() < 3) return -1;
  int64_t n = 0;
  for (size_t k = 2; k < dtype.size(); ++k) {
    if (dtype[k] < '0' || dtype[k] > '9' || n > 1024) return -1;
    n = n * 10 + (dtype[k] - '0');
  }
  return n;
}

NumpyArray convert(const PickleMachine& vm, const Obj* o, int depth) {
  if (o->kind != Kind::Array) fail("an object array holds " + describe(o) + ", not an array");
  if (depth > kMaxObjectDepth) fail("object arrays nested too deep");
  const ArrayRef& r = vm.arrays()[size_t(o->i)];
  if (!r.built) fail("a numpy array without its state (no BUILD after _reconstruct)");
  NumpyArray a;
  a.dtype = r.dtype;
  a.shape = r.shape;
  a.fortran = r.fortran;
  int64_t numel = 1;
  for (int64_t d : a.shape) {
    if (d < 0) fail("a numpy array of shape " + a.shape_text() + " (negative size)");
    if (d > 0 && numel > (int64_t(1) << 40) / d) fail("a numpy array too large to load");
    numel *= d;
  }
  if (a.is_object()) {
    if (!r.objects) fail("an object array without its elements");
    if (int64_t(r.objects->items.size()) != numel)
      fail("an object array of shape " + a.shape_text() + " holds " +
           std::to_string(r.objects->items.size()) + " elements");
    for (const Obj* e : r.objects->items) a.objects.push_back(convert(vm, e, depth + 1));
    return a;
  }
  if (!r.data) fail("a numpy array of dtype " + a.dtype + " without its data");
  const int64_t item = item_size(a.dtype);
  if (item <= 0) fail("unsupported numpy dtype '" + a.dtype + "'");
  if (int64_t(r.data->s.size()) != numel * item)
    fail("a numpy array of dtype " + a.dtype + " and shape " + a.shape_text() + " needs " +
         std::to_string(numel * item) + " bytes but holds " + std::to_string(r.data->s.size()));
  a.bytes = r.data->s;
  return a;
}

}  // namespace

int64_t NumpyArray::numel() const {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

std::string NumpyArray::shape_text() const {
  std::string s = "(";
  for (size_t k = 0; k < shape.size(); ++k) s += (k ? ", " : "") + std::to_string(shape[k]);
  return s + (shape.size() == 1 ? ",)" : ")");
}

std::vector<PickledObject> read_pickle_stream(const std::filesystem::path& path,
                                              size_t max_objects) {
  const std::string name = path.string();
  std::vector<PickledObject> out;
  try {
    InputFile file(path);
    if (file.size() == 0) fail("the file is empty");
    if (file.size() > kMaxStreamBytes) fail("the file is too large for a pickle of results");
    const std::vector<uint8_t> bytes = file.read(0, file.size());
    size_t pos = 0;
    while (pos < bytes.size()) {
      if (out.size() >= max_objects)
        fail("holds more than " + std::to_string(max_objects) + " pickled objects");
      const std::string source = "pickle " + std::to_string(out.size() + 1);
      if (bytes[pos] != 0x80)
        fail(source + " (byte " + std::to_string(pos) +
             ") does not start with a PROTO opcode: not a pickle of protocol 2 or later");
      PickleMachine vm(bytes.data() + pos, bytes.size() - pos, Dialect::Numpy, source);
      const Obj* root = vm.run();
      PickledObject po;
      po.description = describe(root);
      if (root->kind == Kind::Array) {
        try {
          po.array = convert(vm, root, 0);
        } catch (const Malformed& e) {
          fail(source + ": " + e.message);
        }
        po.is_array = true;
      }
      out.push_back(std::move(po));
      pos += vm.consumed();
    }
  } catch (const Malformed& e) {
    throw StunError(name + ": " + e.message);
  } catch (const std::bad_alloc&) {
    throw StunError(name + ": out of memory while reading the file");
  } catch (const std::length_error&) {
    throw StunError(name + ": a size in the file is too large");
  }
  return out;
}

bool looks_like_pickle(const std::filesystem::path& path) {
  try {
    InputFile file(path);
    if (file.size() < 2) return false;
    uint8_t head[2];
    file.read(0, head, 2);
    return head[0] == 0x80 && head[1] >= 2 && head[1] <= 5;
  } catch (...) {
    return false;
  }
}

}  // namespace stun
