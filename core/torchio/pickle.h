#pragma once
// The pickle machine of the torch.save reader and of the numpy pickle reader
// (internal to core/torchio): the subset of pickle that torch.save, and
// pickle.dump of numpy arrays (protocols 2 to 5), emit; interpreted, never
// executed, with every count and index bounded. Torch-free: the numpy pickle
// reader uses it in the light `stun`; core/torchio/tensors.h maps storage
// types to ATen's.

#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "core/torchio/reader.h"
#include "core/torchio/zip.h"

namespace stun::torchio {

// Pickle objects. They live in an arena owned by the machine and point to
// each other with raw pointers, so deep nesting or cycles built by a hostile
// pickle cost neither recursion nor leaks.

enum class Kind : uint8_t {
  None,
  Bool,
  Int,
  BigInt,
  Float,
  String,
  Bytes,
  Tuple,
  List,
  Dict,
  Global,
  Storage,
  Tensor,
  Array,  // a numpy ndarray (index into the machine's arrays)
  Dtype,  // a numpy dtype; s = its descr with byte order ("<f4", "|O8")
  Object
};

struct Obj {
  Kind kind = Kind::None;
  int64_t i = 0;            // Bool, Int; Storage and Tensor: index into the machine's tables
  double f = 0;             // Float
  std::string s;            // String, Bytes; Global and Object: "module.name"
  std::vector<Obj*> items;  // Tuple, List; Dict: key, value, key, value, ...
};

// The element types of torch.save storages this reader knows.
enum class StorageType : uint8_t {
  Float,
  Double,
  Half,
  BFloat16,
  Long,
  Int,
  Short,
  Char,
  Byte,
  Bool
};

struct StorageRef {
  std::string key;
  std::string type_name;             // "torch.FloatStorage"
  std::optional<StorageType> dtype;  // unset: a storage type this reader does not know
  int64_t numel = 0;
  const ZipEntry* record = nullptr;
};

struct TensorRef {
  int64_t storage = 0;
  int64_t offset = 0;
  std::vector<int64_t> size, stride;
};

// A numpy array as its pickle describes it: made by _reconstruct and given
// its state by BUILD (protocols 2-4, and object arrays), or by _frombuffer
// with the data in band (protocol 5).
struct ArrayRef {
  std::string dtype;  // descr with byte order: "<f4", "<i8", "|O8"
  std::vector<int64_t> shape;
  bool fortran = false;
  const Obj* data = nullptr;     // Bytes: the raw data (numeric dtypes)
  const Obj* objects = nullptr;  // List: the elements (object arrays)
  bool built = false;            // shape, dtype and data are set
};

// Which pickles the machine reads. TorchSave: torch.save's data.pkl, where an
// unknown callable becomes an opaque object (optimizer state, say). Numpy: a
// plain pickle of numpy arrays, where every global outside numpy's array
// reconstruction is refused by name.
enum class Dialect { TorchSave, Numpy };

// The element type of a storage type name ("torch.FloatStorage"); unset for
// a name this reader does not know.
std::optional<StorageType> dtype_of_storage(const std::string& name);

// Bytes per element of a storage type.
uint64_t element_size(StorageType t);

// Names of the pickle opcodes (Python's pickletools), for error messages;
// null for a byte that is no opcode.
const char* opcode_name(uint8_t op);

// What an object is, for error messages: "a tuple", "a reference to
// torch.Size", "an object built by argparse.Namespace".
std::string describe(const Obj* o);

// A pickle virtual machine for the subset torch.save and numpy emit. Nothing
// is ever imported or called: GLOBAL yields a name, REDUCE builds an
// OrderedDict, a tensor description, a numpy array or dtype description, or
// (TorchSave only) an opaque object that only records its callable.
class PickleMachine {
 public:
  // torch.save's data.pkl; storages are records of `zip` under `prefix`.
  PickleMachine(const uint8_t* data, size_t size, ZipArchive& zip, std::string prefix)
      : PickleMachine(data, size, &zip, std::move(prefix), Dialect::TorchSave, "data.pkl") {}
  // A plain pickle (no zip archive: persistent ids are refused). `source`
  // names it in messages ("pickle 3").
  PickleMachine(const uint8_t* data, size_t size, Dialect dialect, std::string source)
      : PickleMachine(data, size, nullptr, std::string(), dialect, std::move(source)) {}

  // The folder of the archive, under `prefix`, that holds the storages'
  // records: "data/" for data.pkl, "constants/" for TorchScript's constants.pkl.
  void set_storage_folder(std::string folder) { storage_folder_ = std::move(folder); }

  // Runs the pickle to its STOP; returns the top-level object.
  Obj* run();
  // Bytes read, up to and including STOP: where a following pickle starts.
  size_t consumed() const { return pos_; }

  const std::vector<StorageRef>& storages() const { return storages_; }
  const std::vector<TensorRef>& tensors() const { return tensors_; }
  const std::vector<ArrayRef>& arrays() const { return arrays_; }

 private:
  PickleMachine(const uint8_t* data, size_t size, ZipArchive* zip, std::string prefix,
                Dialect dialect, std::string source);

  // The opcode groups of run(); each returns false for an opcode not its own.
  bool step_framing(uint8_t op);
  bool step_scalar(uint8_t op);
  bool step_container(uint8_t op);
  bool step_memo(uint8_t op);
  bool step_object(uint8_t op);
  [[noreturn]] void unsupported(uint8_t op) const;

  // numpy: the globals a Numpy pickle may name, and what REDUCE and BUILD
  // make of them.
  void check_global(const std::string& name) const;
  Obj* reduce_numpy(const std::string& name, const std::vector<Obj*>& a);
  void build(Obj* target, Obj* state);

  // Fails with `what`, naming the opcode being run and its byte in the source.
  [[noreturn]] void fail_at(const std::string& what) const;
  // The name of the opcode being run, "?" for a byte that is no opcode.
  std::string opcode_label() const;

  // A new object of `kind` in the arena; at most kMaxObjects.
  Obj* make(Kind kind);

  // The next `n` bytes of the pickle; fails if fewer are left.
  const uint8_t* take(uint64_t n);
  uint8_t take_u8() { return *take(1); }
  uint32_t take_u32() { return le32(take(4)); }
  uint64_t take_u64() { return le64(take(8)); }

  // The text up to the next newline (GLOBAL's module or name); the newline is
  // consumed, not returned. At most kMaxGlobalLine bytes.
  std::string take_line();

  // The height of the stack at the last MARK, below which pop() and top() may not reach.
  size_t floor() const { return marks_.empty() ? 0 : marks_.back(); }

  // The stack, at most kMaxStack objects.
  void push(Obj* o);
  Obj* pop();
  Obj* top();
  // Removes the last MARK and returns the objects above it.
  std::vector<Obj*> pop_mark();

  // Pushes a String or Bytes object of the next `n` bytes.
  void push_string(Kind kind, uint64_t n);
  void push_int(int64_t v);
  // LONG1/LONG4: little-endian two's complement; wider than 64 bits stays opaque.
  void push_long(uint64_t n);
  // Pushes the name a GLOBAL or STACK_GLOBAL yields.
  void push_global(const std::string& name);
  // Pushes a new Tuple, List or Dict of `items`.
  void push_container(Kind kind, std::vector<Obj*> items);
  // SETITEM(S) and APPEND(S): adds `items` to `target`, which must be a `kind`.
  void add_items(Obj* target, Kind kind, const std::vector<Obj*>& items);
  // Counts `n` more items in the pickle's containers, at most kMaxContainerItems.
  void count_items(size_t n);

  // PUT: stores the top of the stack at `index`; at most kMaxMemo entries.
  void memo_put(uint64_t index);
  // GET: pushes the object stored at `index`.
  void memo_get(uint64_t index);

  // An object that only records its callable's name.
  Obj* opaque(const Obj* callable);

  static bool is_int(const Obj* o) { return o->kind == Kind::Int || o->kind == Kind::Bool; }

  // The ints of a tuple or list (a size, a stride, a shape) that `what` names
  // in messages; at most kMaxDims.
  std::vector<int64_t> int_tuple(const Obj* o, const char* what);

  // REDUCE: what `callable` applied to `args` stands for; nothing is called.
  Obj* reduce(Obj* callable, Obj* args);

  // BINPERSID: the storage a persistent id names, checked against its record.
  // ('storage', torch.FloatStorage, key, location, numel)
  Obj* persistent_load(const Obj* pid);

  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
  size_t op_pos_ = 0;
  ZipArchive* zip_;
  std::string prefix_;
  std::string storage_folder_ = "data/";
  Dialect dialect_;
  std::string source_;
  std::deque<Obj> arena_;
  std::vector<Obj*> stack_;
  std::vector<size_t> marks_;
  std::unordered_map<uint64_t, Obj*> memo_;
  size_t items_ = 0;
  Obj* none_ = nullptr;
  Obj* true_ = nullptr;
  Obj* false_ = nullptr;
  std::vector<StorageRef> storages_;
  std::unordered_map<std::string, size_t> storage_by_key_;
  std::vector<TensorRef> tensors_;
  std::vector<ArrayRef> arrays_;
};

}  // namespace stun::torchio