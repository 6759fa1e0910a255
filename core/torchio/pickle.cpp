#include "core/torchio/pickle.h"

#include <cstdio>
#include <cstring>

namespace stun::torchio {

// The opcode loop: one case per opcode torch.save emits (and the protocol 3-5
// framing ones), each bounded; anything else is refused by name.
Obj* PickleMachine::run() {
  while (true) {
    if (pos_ >= size_) fail("the pickle ends without a STOP opcode");
    op_pos_ = pos_;
    const uint8_t op = data_[pos_++];
    switch (op) {
      case 0x80: {  // PROTO
        const uint8_t proto = take_u8();
        if (proto > 5) fail_at("unsupported pickle protocol " + std::to_string(proto));
        break;
      }
      case 0x95:
        take(8);
        break;  // FRAME: frames are only a read-ahead hint
      case '}':
        push(make(Kind::Dict));
        break;
      case ']':
        push(make(Kind::List));
        break;
      case ')':
        push(make(Kind::Tuple));
        break;
      case '(':
        if (marks_.size() >= kMaxMarks) fail_at("too many nested MARKs in the pickle");
        marks_.push_back(stack_.size());
        break;
      case '0':  // POP
        if (stack_.size() > floor()) {
          stack_.pop_back();
        } else {
          pop_mark();
        }
        break;
      case '1':
        pop_mark();
        break;  // POP_MARK
      case '2':
        push(top());
        break;  // DUP
      case 'X':
        push_string(Kind::String, take_u32());
        break;  // BINUNICODE
      case 0x8d:
        push_string(Kind::String, take_u64());
        break;    // BINUNICODE8
      case 0x8c:  // SHORT_BINUNICODE
      case 'U':
        push_string(Kind::String, take_u8());
        break;     // SHORT_BINSTRING
      case 'T': {  // BINSTRING
        const int32_t n = int32_t(take_u32());
        if (n < 0) fail_at("negative BINSTRING length");
        push_string(Kind::String, uint64_t(n));
        break;
      }
      case 'C':
        push_string(Kind::Bytes, take_u8());
        break;  // SHORT_BINBYTES
      case 'B':
        push_string(Kind::Bytes, take_u32());
        break;  // BINBYTES
      case 0x8e:
        push_string(Kind::Bytes, take_u64());
        break;  // BINBYTES8
      case 'J':
        push_int(int32_t(take_u32()));
        break;  // BININT
      case 'K':
        push_int(take_u8());
        break;  // BININT1
      case 'M':
        push_int(le16(take(2)));
        break;  // BININT2
      case 0x8a:
        push_long(take_u8());
        break;      // LONG1
      case 0x8b: {  // LONG4
        const int32_t n = int32_t(take_u32());
        if (n < 0) fail_at("negative LONG4 length");
        push_long(uint64_t(n));
        break;
      }
      case 'G': {  // BINFLOAT, big-endian
        const uint8_t* p = take(8);
        uint64_t bits = 0;
        for (int k = 0; k < 8; ++k) bits = (bits << 8) | p[k];
        Obj* o = make(Kind::Float);
        std::memcpy(&o->f, &bits, sizeof bits);
        push(o);
        break;
      }
      case 'N':
        push(none_);
        break;
      case 0x88:
        push(true_);
        break;
      case 0x89:
        push(false_);
        break;
      case 't':
        push_container(Kind::Tuple, pop_mark());
        break;
      case 'l':
        push_container(Kind::List, pop_mark());
        break;
      case 'd': {  // DICT
        std::vector<Obj*> items = pop_mark();
        if (items.size() % 2) fail_at("DICT with an odd number of items");
        push_container(Kind::Dict, std::move(items));
        break;
      }
      case 0x85:
      case 0x86:
      case 0x87: {  // TUPLE1..3
        const size_t n = size_t(op - 0x84);
        if (stack_.size() < floor() + n) fail(std::string(opcode_name(op)) + " on a short stack");
        std::vector<Obj*> items(stack_.end() - std::ptrdiff_t(n), stack_.end());
        stack_.resize(stack_.size() - n);
        push_container(Kind::Tuple, std::move(items));
        break;
      }
      case 's': {  // SETITEM
        Obj* value = pop();
        Obj* key = pop();
        add_items(top(), Kind::Dict, {key, value});
        break;
      }
      case 'u': {  // SETITEMS
        std::vector<Obj*> items = pop_mark();
        if (items.size() % 2) fail_at("SETITEMS with an odd number of items");
        add_items(top(), Kind::Dict, items);
        break;
      }
      case 'a': {  // APPEND
        Obj* value = pop();
        add_items(top(), Kind::List, {value});
        break;
      }
      case 'e': {  // APPENDS
        std::vector<Obj*> items = pop_mark();
        add_items(top(), Kind::List, items);
        break;
      }
      case 'q':
        memo_put(take_u8());
        break;  // BINPUT
      case 'r':
        memo_put(take_u32());
        break;  // LONG_BINPUT
      case 0x94:
        memo_put(memo_.size());
        break;  // MEMOIZE
      case 'h':
        memo_get(take_u8());
        break;  // BINGET
      case 'j':
        memo_get(take_u32());
        break;     // LONG_BINGET
      case 'c': {  // GLOBAL
        std::string module = take_line();
        std::string name = take_line();
        push_global(module + "." + name);
        break;
      }
      case 0x93: {  // STACK_GLOBAL
        Obj* name = pop();
        Obj* module = pop();
        if (name->kind != Kind::String || module->kind != Kind::String)
          fail_at("STACK_GLOBAL with non-string operands");
        push_global(module->s + "." + name->s);
        break;
      }
      case 'R': {  // REDUCE
        Obj* args = pop();
        Obj* callable = pop();
        push(reduce(callable, args));
        break;
      }
      case 0x81: {  // NEWOBJ
        pop();
        Obj* cls = pop();
        push(opaque(cls));
        break;
      }
      case 0x92: {  // NEWOBJ_EX
        pop();
        pop();
        Obj* cls = pop();
        push(opaque(cls));
        break;
      }
      case 'b':  // BUILD: object state (OrderedDict metadata, parameter attributes) is not needed
        pop();
        top();
        break;
      case 'Q':
        push(persistent_load(pop()));
        break;  // BINPERSID
      case '.':
        return pop();  // STOP
      default: {
        const char* name = opcode_name(op);
        char hex[8];
        std::snprintf(hex, sizeof hex, "0x%02x", unsigned(op));
        fail(std::string("unsupported pickle opcode ") + (name ? name : "(unknown)") + " (" + hex +
             ") at byte " + std::to_string(op_pos_) + " of data.pkl");
      }
    }
  }
}

}  // namespace stun::torchio
