#pragma once
// The pickle machine of the torch.save reader and of the numpy pickle reader
// (internal to core/torchio): the subset of pickle that torch.save, and
// pickle.dump of numpy arrays (protocols 2 to 5), emit; interpreted, never
// executed, with every count and index bounded. Torch-free: the numpy pickle
// reader uses it in the light `stun`; core/torchio/tensors.h maps storage
// types to ATen's.

#include <cstdint>
#include <cstring>
#include <deque>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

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

inline std::optional<StorageType> dtype_of_storage(const std::string& name) {
  using T = StorageType;
  static const std::map<std::string, StorageType> types = {
      {"torch.FloatStorage", T::Float},      {"torch.DoubleStorage", T::Double},
      {"torch.HalfStorage", T::Half},        {"torch.BFloat16Storage", T::BFloat16},
      {"torch.LongStorage", T::Long},        {"torch.IntStorage", T::Int},
      {"torch.ShortStorage", T::Short},      {"torch.CharStorage", T::Char},
      {"torch.ByteStorage", T::Byte},        {"torch.BoolStorage", T::Bool},
      {"torch.cuda.FloatStorage", T::Float}, {"torch.cuda.DoubleStorage", T::Double},
      {"torch.cuda.HalfStorage", T::Half},   {"torch.cuda.LongStorage", T::Long},
      {"torch.cuda.IntStorage", T::Int},     {"torch.cuda.ByteStorage", T::Byte},
      {"torch.cuda.BoolStorage", T::Bool}};
  const auto it = types.find(name);
  if (it == types.end()) return std::nullopt;
  return it->second;
}

// Bytes per element of a storage type.
inline uint64_t element_size(StorageType t) {
  switch (t) {
    case StorageType::Double:
    case StorageType::Long:
      return 8;
    case StorageType::Float:
    case StorageType::Int:
      return 4;
    case StorageType::Half:
    case StorageType::BFloat16:
    case StorageType::Short:
      return 2;
    case StorageType::Char:
    case StorageType::Byte:
    case StorageType::Bool:
      return 1;
  }
  return 1;
}

// Names of the pickle opcodes (Python's pickletools), for error messages.
inline const char* opcode_name(uint8_t op) {
  // clang-format off
  static const std::pair<uint8_t, const char*> names[] = {
      {'(', "MARK"}, {'.', "STOP"}, {'0', "POP"}, {'1', "POP_MARK"}, {'2', "DUP"}, {'F', "FLOAT"},
      {'I', "INT"}, {'J', "BININT"}, {'K', "BININT1"}, {'L', "LONG"}, {'M', "BININT2"},
      {'N', "NONE"}, {'P', "PERSID"}, {'Q', "BINPERSID"}, {'R', "REDUCE"}, {'S', "STRING"},
      {'T', "BINSTRING"}, {'U', "SHORT_BINSTRING"}, {'V', "UNICODE"}, {'X', "BINUNICODE"},
      {'a', "APPEND"}, {'b', "BUILD"}, {'c', "GLOBAL"}, {'d', "DICT"}, {'}', "EMPTY_DICT"},
      {'e', "APPENDS"}, {'g', "GET"}, {'h', "BINGET"}, {'i', "INST"}, {'j', "LONG_BINGET"},
      {'l', "LIST"}, {']', "EMPTY_LIST"}, {'o', "OBJ"}, {'p', "PUT"}, {'q', "BINPUT"},
      {'r', "LONG_BINPUT"}, {'s', "SETITEM"}, {'t', "TUPLE"}, {')', "EMPTY_TUPLE"},
      {'u', "SETITEMS"}, {'G', "BINFLOAT"}, {'B', "BINBYTES"}, {'C', "SHORT_BINBYTES"},
      {uint8_t(0x80), "PROTO"}, {uint8_t(0x81), "NEWOBJ"}, {uint8_t(0x82), "EXT1"},
      {uint8_t(0x83), "EXT2"}, {uint8_t(0x84), "EXT4"}, {uint8_t(0x85), "TUPLE1"},
      {uint8_t(0x86), "TUPLE2"}, {uint8_t(0x87), "TUPLE3"}, {uint8_t(0x88), "NEWTRUE"},
      {uint8_t(0x89), "NEWFALSE"}, {uint8_t(0x8a), "LONG1"}, {uint8_t(0x8b), "LONG4"},
      {uint8_t(0x8c), "SHORT_BINUNICODE"}, {uint8_t(0x8d), "BINUNICODE8"},
      {uint8_t(0x8e), "BINBYTES8"}, {uint8_t(0x8f), "EMPTY_SET"}, {uint8_t(0x90), "ADDITEMS"},
      {uint8_t(0x91), "FROZENSET"}, {uint8_t(0x92), "NEWOBJ_EX"}, {uint8_t(0x93), "STACK_GLOBAL"},
      {uint8_t(0x94), "MEMOIZE"}, {uint8_t(0x95), "FRAME"}, {uint8_t(0x96), "BYTEARRAY8"},
      {uint8_t(0x97), "NEXT_BUFFER"}, {uint8_t(0x98), "READONLY_BUFFER"},
  };
  // clang-format on
  for (const auto& [code, name] : names)
    if (code == op) return name;
  return nullptr;
}

inline std::string describe(const Obj* o) {
  switch (o->kind) {
    case Kind::None:
      return "None";
    case Kind::Bool:
      return "a bool";
    case Kind::Int:
    case Kind::BigInt:
      return "an int";
    case Kind::Float:
      return "a float";
    case Kind::String:
      return "a string";
    case Kind::Bytes:
      return "a bytes object";
    case Kind::Tuple:
      return "a tuple";
    case Kind::List:
      return "a list";
    case Kind::Dict:
      return "a dict";
    case Kind::Global:
      return "a reference to " + o->s;
    case Kind::Storage:
      return "a bare storage";
    case Kind::Tensor:
      return "a tensor";
    case Kind::Array:
      return "a numpy array";
    case Kind::Dtype:
      return "a numpy dtype";
    case Kind::Object:
      return "an object built by " + o->s;
  }
  return "an unknown object";
}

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
                Dialect dialect, std::string source)
      : data_(data),
        size_(size),
        zip_(zip),
        prefix_(std::move(prefix)),
        dialect_(dialect),
        source_(std::move(source)) {
    none_ = make(Kind::None);
    true_ = make(Kind::Bool);
    true_->i = 1;
    false_ = make(Kind::Bool);
  }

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

  [[noreturn]] void fail_at(const std::string& what) const {
    fail(what + " (pickle opcode " + opcode_label() + " at byte " + std::to_string(op_pos_) +
         " of " + source_ + ")");
  }

  std::string opcode_label() const {
    const char* name = op_pos_ < size_ ? opcode_name(data_[op_pos_]) : nullptr;
    return name ? name : "?";
  }

  Obj* make(Kind kind) {
    if (arena_.size() >= kMaxObjects) fail_at("the pickle builds too many objects");
    arena_.emplace_back();
    arena_.back().kind = kind;
    return &arena_.back();
  }

  const uint8_t* take(uint64_t n) {
    if (n > size_ - pos_) fail_at("the pickle is truncated");
    const uint8_t* p = data_ + pos_;
    pos_ += size_t(n);
    return p;
  }
  uint8_t take_u8() { return *take(1); }
  uint32_t take_u32() { return le32(take(4)); }
  uint64_t take_u64() { return le64(take(8)); }

  std::string take_line() {
    const size_t start = pos_;
    while (pos_ < size_ && data_[pos_] != '\n') {
      if (pos_ - start > kMaxGlobalLine) fail_at("overlong GLOBAL name");
      ++pos_;
    }
    if (pos_ >= size_) fail_at("the pickle is truncated");
    std::string line(reinterpret_cast<const char*>(data_ + start), pos_ - start);
    ++pos_;
    return line;
  }

  size_t floor() const { return marks_.empty() ? 0 : marks_.back(); }

  void push(Obj* o) {
    if (stack_.size() >= kMaxStack) fail_at("the pickle stack grows too large");
    stack_.push_back(o);
  }
  Obj* pop() {
    if (stack_.size() <= floor()) fail_at("pickle stack underflow");
    Obj* o = stack_.back();
    stack_.pop_back();
    return o;
  }
  Obj* top() {
    if (stack_.size() <= floor()) fail_at("pickle stack underflow");
    return stack_.back();
  }
  std::vector<Obj*> pop_mark() {
    if (marks_.empty()) fail_at("no MARK on the pickle stack");
    const size_t mark = marks_.back();
    marks_.pop_back();
    std::vector<Obj*> items(stack_.begin() + std::ptrdiff_t(mark), stack_.end());
    stack_.resize(mark);
    return items;
  }

  void push_string(Kind kind, uint64_t n) {
    const uint8_t* p = take(n);
    Obj* o = make(kind);
    o->s.assign(reinterpret_cast<const char*>(p), size_t(n));
    push(o);
  }
  void push_int(int64_t v) {
    Obj* o = make(Kind::Int);
    o->i = v;
    push(o);
  }
  // LONG1/LONG4: little-endian two's complement; wider than 64 bits stays opaque.
  void push_long(uint64_t n) {
    const uint8_t* p = take(n);
    if (n > 8) {
      push(make(Kind::BigInt));
      return;
    }
    uint64_t v = 0;
    for (uint64_t k = 0; k < n; ++k) v |= uint64_t(p[k]) << (8 * k);
    if (n > 0 && n < 8 && (p[n - 1] & 0x80)) v |= ~uint64_t(0) << (8 * n);
    int64_t s;
    std::memcpy(&s, &v, sizeof s);
    push_int(s);
  }
  void push_global(const std::string& name) {
    Obj* o = make(Kind::Global);
    o->s = name;
    push(o);
  }
  void push_container(Kind kind, std::vector<Obj*> items) {
    count_items(items.size());
    Obj* o = make(kind);
    o->items = std::move(items);
    push(o);
  }
  void add_items(Obj* target, Kind kind, const std::vector<Obj*>& items) {
    if (target->kind != kind)
      fail_at(std::string(kind == Kind::Dict ? "setting items on " : "appending to ") +
              describe(target));
    count_items(items.size());
    target->items.insert(target->items.end(), items.begin(), items.end());
  }
  void count_items(size_t n) {
    items_ += n;
    if (items_ > kMaxContainerItems) fail_at("the pickle's containers hold too many items");
  }

  void memo_put(uint64_t index) {
    Obj* o = top();
    if (memo_.size() >= kMaxMemo && !memo_.count(index)) fail_at("the pickle memo grows too large");
    memo_[index] = o;
  }
  void memo_get(uint64_t index) {
    const auto it = memo_.find(index);
    if (it == memo_.end())
      fail_at("memo entry " + std::to_string(index) + " is read before it is stored");
    push(it->second);
  }

  Obj* opaque(const Obj* callable) {
    Obj* o = make(Kind::Object);
    o->s = callable->kind == Kind::Global ? callable->s : describe(callable);
    return o;
  }

  static bool is_int(const Obj* o) { return o->kind == Kind::Int || o->kind == Kind::Bool; }

  std::vector<int64_t> int_tuple(const Obj* o, const char* what) {
    if (o->kind != Kind::Tuple && o->kind != Kind::List)
      fail_at(std::string(what) + " is not a tuple");
    if (o->items.size() > kMaxDims) fail_at(std::string(what) + " has too many dimensions");
    std::vector<int64_t> out;
    for (const Obj* v : o->items) {
      if (!is_int(v)) fail_at(std::string(what) + " holds " + describe(v) + ", not an int");
      out.push_back(v->i);
    }
    return out;
  }

  Obj* reduce(Obj* callable, Obj* args) {
    if (args->kind != Kind::Tuple)
      fail_at("REDUCE arguments are " + describe(args) + ", not a tuple");
    const std::string name = callable->kind == Kind::Global ? callable->s : std::string();
    const std::vector<Obj*>& a = args->items;
    if (dialect_ == Dialect::Numpy) return reduce_numpy(name, a);
    if (name == "collections.OrderedDict") {
      Obj* d = make(Kind::Dict);
      if (!a.empty() && (a[0]->kind == Kind::List || a[0]->kind == Kind::Tuple)) {
        for (const Obj* pair : a[0]->items) {
          if ((pair->kind != Kind::Tuple && pair->kind != Kind::List) || pair->items.size() != 2)
            fail_at("OrderedDict built from something other than pairs");
          add_items(d, Kind::Dict, pair->items);
        }
      }
      return d;
    }
    if (name == "torch._utils._rebuild_tensor_v2" || name == "torch._utils._rebuild_tensor") {
      if (a.size() < 4) fail_at(name + " called with " + std::to_string(a.size()) + " arguments");
      if (a[0]->kind != Kind::Storage)
        fail_at(name + " applied to " + describe(a[0]) + ", not a storage");
      if (!is_int(a[1])) fail_at(name + ": the storage offset is " + describe(a[1]));
      TensorRef t;
      t.storage = a[0]->i;
      t.offset = a[1]->i;
      t.size = int_tuple(a[2], "the tensor size");
      t.stride = int_tuple(a[3], "the tensor stride");
      if (t.size.size() != t.stride.size())
        fail_at("tensor size and stride have different lengths");
      Obj* o = make(Kind::Tensor);
      o->i = int64_t(tensors_.size());
      tensors_.push_back(std::move(t));
      return o;
    }
    if (name == "torch._utils._rebuild_parameter" ||
        name == "torch._utils._rebuild_parameter_with_state") {
      if (a.empty() || a[0]->kind != Kind::Tensor)
        fail_at(name + " applied to something other than a tensor");
      return a[0];
    }
    return opaque(callable);
  }

  // ('storage', torch.FloatStorage, key, location, numel)
  Obj* persistent_load(const Obj* pid) {
    if (!zip_) fail_at("a persistent id in a plain pickle (only torch.save files have them)");
    const std::vector<Obj*>& p = pid->items;
    if (pid->kind != Kind::Tuple || p.size() != 5 || p[0]->kind != Kind::String ||
        p[0]->s != "storage" || p[1]->kind != Kind::Global || p[2]->kind != Kind::String ||
        !is_int(p[4]))
      fail_at("persistent id is not a ('storage', type, key, location, numel) tuple");
    const std::string& key = p[2]->s;
    const auto known = storage_by_key_.find(key);
    if (known != storage_by_key_.end()) {
      if (storages_[known->second].type_name != p[1]->s)
        fail_at("storage '" + key + "' is used with two types");
      Obj* o = make(Kind::Storage);
      o->i = int64_t(known->second);
      return o;
    }
    StorageRef s;
    s.key = key;
    s.type_name = p[1]->s;
    s.dtype = dtype_of_storage(s.type_name);
    s.numel = p[4]->i;
    const std::string record = prefix_ + storage_folder_ + key;
    s.record = zip_->find(record);
    if (!s.record)
      fail_at("tensor storage '" + key + "' refers to record '" + record +
              "', which is not in the archive");
    if (s.numel < 0) fail_at("storage '" + key + "' has a negative element count");
    if (s.dtype) {
      const uint64_t elem = element_size(*s.dtype);
      if (uint64_t(s.numel) > std::numeric_limits<uint64_t>::max() / elem ||
          uint64_t(s.numel) * elem != s.record->size)
        fail_at("storage '" + key + "' declares " + std::to_string(s.numel) + " elements of " +
                s.type_name + " but its record holds " + std::to_string(s.record->size) + " bytes");
    }
    storage_by_key_.emplace(key, storages_.size());
    Obj* o = make(Kind::Storage);
    o->i = int64_t(storages_.size());
    storages_.push_back(std::move(s));
    return o;
  }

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
