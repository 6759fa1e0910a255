#include "core/torchio/pickle.h"

#include <cstdio>
#include <cstring>

namespace stun::torchio {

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
