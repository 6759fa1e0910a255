#include "core/torchio/pickle.h"

#include <cstdio>
#include <cstring>
#include <limits>
#include <map>
#include <utility>

#include "core/torchio/reader.h"

namespace stun::torchio {

std::optional<StorageType> dtype_of_storage(const std::string& name) {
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

uint64_t element_size(StorageType t) {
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

const char* opcode_name(uint8_t op) {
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

std::string describe(const Obj* o) {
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

PickleMachine::PickleMachine(const uint8_t* data, size_t size, ZipArchive* zip, std::string prefix,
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

void PickleMachine::fail_at(const std::string& what) const {
  fail(what + " (pickle opcode " + opcode_label() + " at byte " + std::to_string(op_pos_) + " of " +
       source_ + ")");
}

std::string PickleMachine::opcode_label() const {
  const char* name = op_pos_ < size_ ? opcode_name(data_[op_pos_]) : nullptr;
  return name ? name : "?";
}

Obj* PickleMachine::make(Kind kind) {
  if (arena_.size() >= kMaxObjects) fail_at("the pickle builds too many objects");
  arena_.emplace_back();
  arena_.back().kind = kind;
  return &arena_.back();
}

const uint8_t* PickleMachine::take(uint64_t n) {
  if (n > size_ - pos_) fail_at("the pickle is truncated");
  const uint8_t* p = data_ + pos_;
  pos_ += size_t(n);
  return p;
}

std::string PickleMachine::take_line() {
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

void PickleMachine::push(Obj* o) {
  if (stack_.size() >= kMaxStack) fail_at("the pickle stack grows too large");
  stack_.push_back(o);
}

Obj* PickleMachine::pop() {
  if (stack_.size() <= floor()) fail_at("pickle stack underflow");
  Obj* o = stack_.back();
  stack_.pop_back();
  return o;
}

Obj* PickleMachine::top() {
  if (stack_.size() <= floor()) fail_at("pickle stack underflow");
  return stack_.back();
}

std::vector<Obj*> PickleMachine::pop_mark() {
  if (marks_.empty()) fail_at("no MARK on the pickle stack");
  const size_t mark = marks_.back();
  marks_.pop_back();
  std::vector<Obj*> items(stack_.begin() + std::ptrdiff_t(mark), stack_.end());
  stack_.resize(mark);
  return items;
}

void PickleMachine::push_string(Kind kind, uint64_t n) {
  const uint8_t* p = take(n);
  Obj* o = make(kind);
  o->s.assign(reinterpret_cast<const char*>(p), size_t(n));
  push(o);
}

void PickleMachine::push_int(int64_t v) {
  Obj* o = make(Kind::Int);
  o->i = v;
  push(o);
}

void PickleMachine::push_long(uint64_t n) {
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

void PickleMachine::push_global(const std::string& name) {
  Obj* o = make(Kind::Global);
  o->s = name;
  push(o);
}

void PickleMachine::push_container(Kind kind, std::vector<Obj*> items) {
  count_items(items.size());
  Obj* o = make(kind);
  o->items = std::move(items);
  push(o);
}

void PickleMachine::add_items(Obj* target, Kind kind, const std::vector<Obj*>& items) {
  if (target->kind != kind)
    fail_at(std::string(kind == Kind::Dict ? "setting items on " : "appending to ") +
            describe(target));
  count_items(items.size());
  target->items.insert(target->items.end(), items.begin(), items.end());
}

void PickleMachine::count_items(size_t n) {
  items_ += n;
  if (items_ > kMaxContainerItems) fail_at("the pickle's containers hold too many items");
}

void PickleMachine::memo_put(uint64_t index) {
  Obj* o = top();
  if (memo_.size() >= kMaxMemo && !memo_.count(index)) fail_at("the pickle memo grows too large");
  memo_[index] = o;
}

void PickleMachine::memo_get(uint64_t index) {
  const auto it = memo_.find(index);
  if (it == memo_.end())
    fail_at("memo entry " + std::to_string(index) + " is read before it is stored");
  push(it->second);
}

Obj* PickleMachine::opaque(const Obj* callable) {
  Obj* o = make(Kind::Object);
  o->s = callable->kind == Kind::Global ? callable->s : describe(callable);
  return o;
}

std::vector<int64_t> PickleMachine::int_tuple(const Obj* o, const char* what) {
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

Obj* PickleMachine::reduce(Obj* callable, Obj* args) {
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
    if (t.size.size() != t.stride.size()) fail_at("tensor size and stride have different lengths");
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

Obj* PickleMachine::persistent_load(const Obj* pid) {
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

// The opcode loop: each opcode belongs to one group below; anything else is
// refused by name.
Obj* PickleMachine::run() {
  while (true) {
    if (pos_ >= size_) fail("the pickle ends without a STOP opcode (" + source_ + ")");
    op_pos_ = pos_;
    const uint8_t op = data_[pos_++];
    if (op == '.') return pop();  // STOP
    if (!(step_framing(op) || step_scalar(op) || step_container(op) || step_memo(op) ||
          step_object(op)))
      unsupported(op);
  }
}

void PickleMachine::unsupported(uint8_t op) const {
  const char* name = opcode_name(op);
  char hex[8];
  std::snprintf(hex, sizeof hex, "0x%02x", unsigned(op));
  if (op == 0x97 || op == 0x98)
    fail(std::string("unsupported pickle opcode ") + name + " (" + hex + ") at byte " +
         std::to_string(op_pos_) + " of " + source_ +
         ": the pickle refers to out-of-band buffers, which a file cannot carry");
  fail(std::string("unsupported pickle opcode ") + (name ? name : "(unknown)") + " (" + hex +
       ") at byte " + std::to_string(op_pos_) + " of " + source_);
}

// PROTO, FRAME, MARK and the stack.
bool PickleMachine::step_framing(uint8_t op) {
  switch (op) {
    case 0x80: {  // PROTO
      const uint8_t proto = take_u8();
      if (proto > 5) fail_at("unsupported pickle protocol " + std::to_string(proto));
      return true;
    }
    case 0x95:  // FRAME: frames are only a read-ahead hint
      take(8);
      return true;
    case '(':
      if (marks_.size() >= kMaxMarks) fail_at("too many nested MARKs in the pickle");
      marks_.push_back(stack_.size());
      return true;
    case '0':  // POP
      if (stack_.size() > floor()) {
        stack_.pop_back();
      } else {
        pop_mark();
      }
      return true;
    case '1':  // POP_MARK
      pop_mark();
      return true;
    case '2':  // DUP
      push(top());
      return true;
    default:
      return false;
  }
}

// Strings, bytes, numbers, None and the booleans.
bool PickleMachine::step_scalar(uint8_t op) {
  switch (op) {
    case 'X':  // BINUNICODE
      push_string(Kind::String, take_u32());
      return true;
    case 0x8d:  // BINUNICODE8
      push_string(Kind::String, take_u64());
      return true;
    case 0x8c:  // SHORT_BINUNICODE
    case 'U':   // SHORT_BINSTRING
      push_string(Kind::String, take_u8());
      return true;
    case 'T': {  // BINSTRING
      const int32_t n = int32_t(take_u32());
      if (n < 0) fail_at("negative BINSTRING length");
      push_string(Kind::String, uint64_t(n));
      return true;
    }
    case 'C':  // SHORT_BINBYTES
      push_string(Kind::Bytes, take_u8());
      return true;
    case 'B':  // BINBYTES
      push_string(Kind::Bytes, take_u32());
      return true;
    case 0x8e:  // BINBYTES8
    case 0x96:  // BYTEARRAY8 (protocol 5: an in-band PickleBuffer of a writable array)
      push_string(Kind::Bytes, take_u64());
      return true;
    case 'J':  // BININT
      push_int(int32_t(take_u32()));
      return true;
    case 'K':  // BININT1
      push_int(take_u8());
      return true;
    case 'M':  // BININT2
      push_int(le16(take(2)));
      return true;
    case 0x8a:  // LONG1
      push_long(take_u8());
      return true;
    case 0x8b: {  // LONG4
      const int32_t n = int32_t(take_u32());
      if (n < 0) fail_at("negative LONG4 length");
      push_long(uint64_t(n));
      return true;
    }
    case 'G': {  // BINFLOAT, big-endian
      const uint8_t* p = take(8);
      uint64_t bits = 0;
      for (int k = 0; k < 8; ++k) bits = (bits << 8) | p[k];
      Obj* o = make(Kind::Float);
      std::memcpy(&o->f, &bits, sizeof bits);
      push(o);
      return true;
    }
    case 'N':
      push(none_);
      return true;
    case 0x88:  // NEWTRUE
      push(true_);
      return true;
    case 0x89:  // NEWFALSE
      push(false_);
      return true;
    default:
      return false;
  }
}

// Tuples, lists and dicts.
bool PickleMachine::step_container(uint8_t op) {
  switch (op) {
    case '}':
      push(make(Kind::Dict));
      return true;
    case ']':
      push(make(Kind::List));
      return true;
    case ')':
      push(make(Kind::Tuple));
      return true;
    case 't':
      push_container(Kind::Tuple, pop_mark());
      return true;
    case 'l':
      push_container(Kind::List, pop_mark());
      return true;
    case 'd': {  // DICT
      std::vector<Obj*> items = pop_mark();
      if (items.size() % 2) fail_at("DICT with an odd number of items");
      push_container(Kind::Dict, std::move(items));
      return true;
    }
    case 0x85:
    case 0x86:
    case 0x87: {  // TUPLE1..3
      const size_t n = size_t(op - 0x84);
      if (stack_.size() < floor() + n) fail_at(std::string(opcode_name(op)) + " on a short stack");
      std::vector<Obj*> items(stack_.end() - std::ptrdiff_t(n), stack_.end());
      stack_.resize(stack_.size() - n);
      push_container(Kind::Tuple, std::move(items));
      return true;
    }
    case 's': {  // SETITEM
      Obj* value = pop();
      Obj* key = pop();
      add_items(top(), Kind::Dict, {key, value});
      return true;
    }
    case 'u': {  // SETITEMS
      std::vector<Obj*> items = pop_mark();
      if (items.size() % 2) fail_at("SETITEMS with an odd number of items");
      add_items(top(), Kind::Dict, items);
      return true;
    }
    case 'a': {  // APPEND
      Obj* value = pop();
      add_items(top(), Kind::List, {value});
      return true;
    }
    case 'e': {  // APPENDS
      std::vector<Obj*> items = pop_mark();
      add_items(top(), Kind::List, items);
      return true;
    }
    default:
      return false;
  }
}

bool PickleMachine::step_memo(uint8_t op) {
  switch (op) {
    case 'q':  // BINPUT
      memo_put(take_u8());
      return true;
    case 'r':  // LONG_BINPUT
      memo_put(take_u32());
      return true;
    case 0x94:  // MEMOIZE
      memo_put(memo_.size());
      return true;
    case 'h':  // BINGET
      memo_get(take_u8());
      return true;
    case 'j':  // LONG_BINGET
      memo_get(take_u32());
      return true;
    default:
      return false;
  }
}

// Globals and the objects built from them.
bool PickleMachine::step_object(uint8_t op) {
  switch (op) {
    case 'c': {  // GLOBAL
      std::string module = take_line();
      std::string name = take_line();
      check_global(module + "." + name);
      push_global(module + "." + name);
      return true;
    }
    case 0x93: {  // STACK_GLOBAL
      Obj* name = pop();
      Obj* module = pop();
      if (name->kind != Kind::String || module->kind != Kind::String)
        fail_at("STACK_GLOBAL with non-string operands");
      check_global(module->s + "." + name->s);
      push_global(module->s + "." + name->s);
      return true;
    }
    case 'R': {  // REDUCE
      Obj* args = pop();
      Obj* callable = pop();
      push(reduce(callable, args));
      return true;
    }
    case 0x81: {  // NEWOBJ
      pop();
      Obj* cls = pop();
      if (dialect_ == Dialect::Numpy) fail_at("NEWOBJ of " + describe(cls) + " in a numpy pickle");
      push(opaque(cls));
      return true;
    }
    case 0x92: {  // NEWOBJ_EX
      pop();
      pop();
      Obj* cls = pop();
      if (dialect_ == Dialect::Numpy)
        fail_at("NEWOBJ_EX of " + describe(cls) + " in a numpy pickle");
      push(opaque(cls));
      return true;
    }
    case 'b': {  // BUILD
      Obj* state = pop();
      build(top(), state);
      return true;
    }
    case 'Q':  // BINPERSID
      push(persistent_load(pop()));
      return true;
    default:
      return false;
  }
}

namespace {

// The globals a numpy pickle names, under NumPy 1's module names and NumPy
// 2's (numpy._core); _codecs.encode is how protocol 2 pickles bytes.
bool is_reconstruct(const std::string& n) {
  return n == "numpy.core.multiarray._reconstruct" || n == "numpy._core.multiarray._reconstruct";
}
bool is_frombuffer(const std::string& n) {
  return n == "numpy.core.numeric._frombuffer" || n == "numpy._core.numeric._frombuffer";
}

}  // namespace

void PickleMachine::check_global(const std::string& name) const {
  if (dialect_ != Dialect::Numpy) return;
  if (is_reconstruct(name) || is_frombuffer(name) || name == "numpy.ndarray" ||
      name == "numpy.dtype" || name == "_codecs.encode")
    return;
  fail_at("refused global '" + name +
          "': a numpy pickle may only name numpy's array reconstruction (nothing is ever "
          "imported or called)");
}

Obj* PickleMachine::reduce_numpy(const std::string& name, const std::vector<Obj*>& a) {
  if (is_reconstruct(name)) {  // _reconstruct(ndarray, (0,), b'b'): state follows in BUILD
    Obj* o = make(Kind::Array);
    o->i = int64_t(arrays_.size());
    arrays_.emplace_back();
    return o;
  }
  if (name == "numpy.dtype") {  // dtype('f4', False, True): byte order follows in BUILD
    if (a.empty() || a[0]->kind != Kind::String) fail_at("numpy.dtype without a type string");
    Obj* o = make(Kind::Dtype);
    o->s = "=" + a[0]->s;
    return o;
  }
  if (is_frombuffer(name)) {  // _frombuffer(buffer, dtype, shape, order)
    if (a.size() != 4 || (a[0]->kind != Kind::Bytes && a[0]->kind != Kind::String) ||
        a[1]->kind != Kind::Dtype || a[3]->kind != Kind::String)
      fail_at(name + " called with arguments other than (buffer, dtype, shape, order)");
    ArrayRef r;
    r.dtype = a[1]->s;
    r.shape = int_tuple(a[2], "the array shape");
    r.fortran = a[3]->s == "F";
    r.data = a[0];
    r.built = true;
    Obj* o = make(Kind::Array);
    o->i = int64_t(arrays_.size());
    arrays_.push_back(std::move(r));
    return o;
  }
  if (name == "_codecs.encode") {  // protocol 2's bytes: encode(latin-1 text, 'latin1')
    if (a.size() != 2 || a[0]->kind != Kind::String || a[1]->kind != Kind::String ||
        (a[1]->s != "latin1" && a[1]->s != "latin-1"))
      fail_at("_codecs.encode other than of latin-1 text");
    Obj* o = make(Kind::Bytes);
    const std::string& u = a[0]->s;  // UTF-8 of code points < 256
    for (size_t k = 0; k < u.size(); ++k) {
      const auto c = uint8_t(u[k]);
      if (c < 0x80) {
        o->s += char(c);
      } else if ((c == 0xc2 || c == 0xc3) && k + 1 < u.size()) {
        o->s += char(((c & 0x03) << 6) | (uint8_t(u[++k]) & 0x3f));
      } else {
        fail_at("_codecs.encode of a character outside latin-1");
      }
    }
    return o;
  }
  fail_at("REDUCE of '" + name + "' in a numpy pickle");
}

void PickleMachine::build(Obj* target, Obj* state) {
  if (target->kind == Kind::Array) {
    // ndarray.__setstate__((version, shape, dtype, is_fortran, rawdata))
    const std::vector<Obj*>& st = state->items;
    if (state->kind != Kind::Tuple || st.size() != 5 || st[2]->kind != Kind::Dtype ||
        !is_int(st[3]))
      fail_at("numpy array state is not (version, shape, dtype, is_fortran, data)");
    ArrayRef& r = arrays_[size_t(target->i)];
    r.shape = int_tuple(st[1], "the array shape");
    r.dtype = st[2]->s;
    r.fortran = st[3]->i != 0;
    if (st[4]->kind == Kind::Bytes || st[4]->kind == Kind::String) {
      r.data = st[4];
    } else if (st[4]->kind == Kind::List) {
      r.objects = st[4];
    } else {
      fail_at("numpy array data is " + describe(st[4]));
    }
    r.built = true;
    return;
  }
  if (target->kind == Kind::Dtype) {
    // dtype.__setstate__((3, byte order, subarray, names, fields, ...))
    const std::vector<Obj*>& st = state->items;
    if (state->kind != Kind::Tuple || st.size() < 2 || st[1]->kind != Kind::String ||
        st[1]->s.size() != 1)
      fail_at("numpy dtype state without a byte order");
    if (st.size() > 3 && st[2]->kind != Kind::None)
      fail_at("numpy sub-array dtypes are not supported");
    if (st.size() > 4 && st[3]->kind != Kind::None)
      fail_at("numpy structured dtypes (with fields) are not supported");
    target->s = st[1]->s + target->s.substr(1);
    return;
  }
  // torch.save: object state (OrderedDict metadata, parameter attributes)
  // is not needed.
  if (dialect_ == Dialect::Numpy) fail_at("BUILD on " + describe(target) + " in a numpy pickle");
}

}  // namespace stun::torchio
