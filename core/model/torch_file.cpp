#include "core/model/torch_file.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <fstream>
#include <limits>
#include <new>
#include <optional>
#include <unordered_map>

#ifdef STUN_HAVE_ZLIB
#include <zlib.h>
#endif

#include "core/util/error.h"

namespace stun {
namespace {

namespace fs = std::filesystem;

// Bounds on what a file may ask of the reader. Real state dicts stay far below
// them (a ResNet-50 checkpoint with optimizer state: 1,000 entries, a 60 kB
// pickle, 20k pickle objects).
constexpr uint64_t kMaxZipEntries = uint64_t(1) << 20;
constexpr uint64_t kMaxPickleBytes = uint64_t(256) << 20;
constexpr size_t kMaxStack = size_t(1) << 20;
constexpr size_t kMaxMarks = size_t(1) << 16;
constexpr size_t kMaxMemo = size_t(1) << 22;
constexpr size_t kMaxObjects = size_t(1) << 22;
constexpr size_t kMaxContainerItems = size_t(1) << 24;
constexpr size_t kMaxGlobalLine = 512;
constexpr size_t kMaxDims = 64;
// A view may have more elements than its storage only through zero strides
// (an expanded tensor); its contiguous copy is limited to this many elements.
constexpr int64_t kMaxExpandedElements = int64_t(1) << 26;
// Deflate cannot compress better than about 1032:1.
constexpr uint64_t kMaxDeflateRatio = 1100;

// Thrown inside the reader; read_torch_file adds the file name.
struct Malformed {
  std::string message;
};

[[noreturn]] void fail(std::string message) { throw Malformed{std::move(message)}; }

uint16_t le16(const uint8_t* p) { return uint16_t(p[0] | (p[1] << 8)); }
uint32_t le32(const uint8_t* p) {
  return uint32_t(p[0]) | (uint32_t(p[1]) << 8) | (uint32_t(p[2]) << 16) | (uint32_t(p[3]) << 24);
}
uint64_t le64(const uint8_t* p) { return uint64_t(le32(p)) | (uint64_t(le32(p + 4)) << 32); }

// a + b, failing instead of wrapping around.
uint64_t checked_add(uint64_t a, uint64_t b, const char* what) {
  if (a > std::numeric_limits<uint64_t>::max() - b) fail(std::string(what) + " overflows");
  return a + b;
}

uint32_t crc32_of(const uint8_t* data, uint64_t n) {
#ifdef STUN_HAVE_ZLIB
  uLong crc = crc32(0L, Z_NULL, 0);
  while (n > 0) {
    const uInt chunk = uInt(std::min<uint64_t>(n, uint64_t(1) << 30));
    crc = crc32(crc, data, chunk);
    data += chunk;
    n -= chunk;
  }
  return uint32_t(crc);
#else
  static const std::array<uint32_t, 256> table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  uint32_t c = 0xFFFFFFFFu;
  for (uint64_t i = 0; i < n; ++i) c = table[(c ^ data[i]) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
#endif
}

// ---------------------------------------------------------------------------
// Random access to the file, every read checked against its size.

class InputFile {
 public:
  explicit InputFile(const fs::path& path) : in_(path, std::ios::binary) {
    std::error_code ec;
    if (fs::is_directory(path, ec)) fail("is a directory, not a file");
    if (!in_) fail("cannot open the file");
    in_.seekg(0, std::ios::end);
    const auto end = in_.tellg();
    if (end < 0) fail("cannot determine the file size");
    size_ = uint64_t(end);
  }

  uint64_t size() const { return size_; }

  void read(uint64_t offset, void* dst, uint64_t n) {
    if (offset > size_ || n > size_ - offset)
      fail("read of " + std::to_string(n) + " bytes at offset " + std::to_string(offset) +
           " goes past the end of the file (" + std::to_string(size_) +
           " bytes): the file is truncated or an offset is corrupted");
    if (n == 0) return;
    in_.clear();
    in_.seekg(std::streamoff(offset));
    in_.read(static_cast<char*>(dst), std::streamsize(n));
    if (!in_ || uint64_t(in_.gcount()) != n) fail("read error at offset " + std::to_string(offset));
  }

  std::vector<uint8_t> read(uint64_t offset, uint64_t n) {
    if (offset > size_ || n > size_ - offset) read(offset, nullptr, n);  // fails with the message
    std::vector<uint8_t> out(n);
    read(offset, out.data(), n);
    return out;
  }

 private:
  std::ifstream in_;
  uint64_t size_ = 0;
};

// ---------------------------------------------------------------------------
// Zip archive: central directory, stored and (with zlib) deflated entries.

struct ZipEntry {
  std::string name;
  uint16_t method = 0;
  uint32_t crc = 0;
  uint64_t compressed_size = 0;
  uint64_t size = 0;
  uint64_t local_offset = 0;
};

class ZipArchive {
 public:
  explicit ZipArchive(InputFile& file) : file_(file) { read_central_directory(); }

  const std::vector<ZipEntry>& entries() const { return entries_; }

  const ZipEntry* find(const std::string& name) const {
    const auto it = by_name_.find(name);
    return it == by_name_.end() ? nullptr : &entries_[it->second];
  }

  // Checks an entry's offsets and sizes against the file, so that `size` bytes
  // may be allocated for it: a stored entry is no larger than the file, a
  // deflated one no larger than deflate's best ratio allows.
  void validate(const ZipEntry& e) {
    data_offset(e);
    if (e.method == 0 && e.size != e.compressed_size)
      fail("record '" + e.name + "' is stored with compressed size " +
           std::to_string(e.compressed_size) + " != size " + std::to_string(e.size));
    if (e.method == 8 && e.size / kMaxDeflateRatio > e.compressed_size + 1024)
      fail("record '" + e.name + "' claims an implausible uncompressed size " +
           std::to_string(e.size));
  }

  // Reads an entry's uncompressed bytes into `dst` (entry.size bytes) and checks the CRC.
  void read(const ZipEntry& e, uint8_t* dst) {
    validate(e);
    const uint64_t data = data_offset(e);
    if (e.method == 0) {
      file_.read(data, dst, e.size);
    } else if (e.method == 8) {
      inflate_entry(e, data, dst);
    } else {
      fail("record '" + e.name + "' uses zip compression method " + std::to_string(e.method) +
           "; only stored and deflated records are supported");
    }
    if (crc32_of(dst, e.size) != e.crc)
      fail("record '" + e.name + "' fails its CRC check: the file is corrupted");
  }

  std::vector<uint8_t> read(const ZipEntry& e) {
    validate(e);
    std::vector<uint8_t> out(e.size);
    read(e, out.data());
    return out;
  }

 private:
  void read_central_directory() {
    const uint64_t size = file_.size();
    const uint64_t tail_size = std::min<uint64_t>(size, 22 + 0xFFFF);
    const uint64_t tail_start = size - tail_size;
    const std::vector<uint8_t> tail = file_.read(tail_start, tail_size);
    std::optional<uint64_t> eocd;
    for (uint64_t i = tail_size >= 22 ? tail_size - 22 + 1 : 0; i-- > 0;) {
      if (le32(&tail[i]) == 0x06054b50u && i + 22 + le16(&tail[i + 20]) <= tail_size) {
        eocd = i;
        break;
      }
    }
    if (!eocd)
      fail(
          "no zip end-of-central-directory record: the file is truncated or not a zip "
          "archive");
    const uint8_t* e = &tail[*eocd];
    const uint64_t eocd_pos = tail_start + *eocd;
    uint64_t count = le16(e + 10);
    uint64_t cd_size = le32(e + 12);
    uint64_t cd_offset = le32(e + 16);
    uint64_t cd_limit = eocd_pos;
    if (count == 0xFFFF || cd_size == 0xFFFFFFFFu || cd_offset == 0xFFFFFFFFu) {
      if (eocd_pos < 20) fail("zip64 archive without a zip64 end-of-central-directory locator");
      const std::vector<uint8_t> loc = file_.read(eocd_pos - 20, 20);
      if (le32(loc.data()) != 0x07064b50u)
        fail("zip64 archive without a zip64 end-of-central-directory locator");
      const uint64_t z64 = le64(&loc[8]);
      if (z64 > eocd_pos - 20 || eocd_pos - 20 - z64 < 56)
        fail("bad zip64 end-of-central-directory offset");
      const std::vector<uint8_t> rec = file_.read(z64, 56);
      if (le32(rec.data()) != 0x06064b50u) fail("bad zip64 end-of-central-directory record");
      count = le64(&rec[32]);
      cd_size = le64(&rec[40]);
      cd_offset = le64(&rec[48]);
      cd_limit = z64;
    } else if (le16(e + 4) != 0 || le16(e + 6) != 0) {
      fail("multi-part zip archives are not supported");
    }
    if (checked_add(cd_offset, cd_size, "central directory end") > cd_limit)
      fail("the zip central directory lies outside the file: truncated or corrupted");
    if (count > kMaxZipEntries || count > cd_size / 46)
      fail("the zip central directory claims " + std::to_string(count) +
           " entries, more than it can hold");
    cd_offset_ = cd_offset;
    const std::vector<uint8_t> cd = file_.read(cd_offset, cd_size);
    entries_.reserve(count);
    uint64_t p = 0;
    for (uint64_t i = 0; i < count; ++i) {
      if (cd_size - p < 46 || le32(&cd[p]) != 0x02014b50u)
        fail("zip central directory entry " + std::to_string(i) + " is corrupted");
      const uint8_t* c = &cd[p];
      const uint16_t flags = le16(c + 8);
      ZipEntry entry;
      entry.method = le16(c + 10);
      entry.crc = le32(c + 16);
      entry.compressed_size = le32(c + 20);
      entry.size = le32(c + 24);
      const uint64_t name_len = le16(c + 28), extra_len = le16(c + 30), comment_len = le16(c + 32);
      entry.local_offset = le32(c + 42);
      if (cd_size - p - 46 < name_len + extra_len + comment_len)
        fail("zip central directory entry " + std::to_string(i) + " is corrupted");
      entry.name.assign(reinterpret_cast<const char*>(c + 46), name_len);
      parse_zip64_extra(c + 46 + name_len, extra_len, &entry);
      if (flags & 1) fail("record '" + entry.name + "' is encrypted");
      if (entry.local_offset >= cd_offset)
        fail("record '" + entry.name + "' has a bad offset: the file is corrupted");
      p += 46 + name_len + extra_len + comment_len;
      by_name_.emplace(entry.name, entries_.size());
      entries_.push_back(std::move(entry));
    }
  }

  static void parse_zip64_extra(const uint8_t* x, uint64_t len, ZipEntry* entry) {
    uint64_t q = 0;
    while (len - q >= 4) {
      const uint16_t id = le16(x + q), n = le16(x + q + 2);
      if (len - q - 4 < n) break;
      if (id == 0x0001) {
        const uint8_t* f = x + q + 4;
        uint64_t used = 0;
        auto take = [&](uint64_t* v) {
          if (n - used < 8) fail("record '" + entry->name + "' has a truncated zip64 field");
          *v = le64(f + used);
          used += 8;
        };
        if (entry->size == 0xFFFFFFFFu) take(&entry->size);
        if (entry->compressed_size == 0xFFFFFFFFu) take(&entry->compressed_size);
        if (entry->local_offset == 0xFFFFFFFFu) take(&entry->local_offset);
      }
      q += 4 + n;
    }
  }

  uint64_t data_offset(const ZipEntry& e) {
    const std::vector<uint8_t> h = file_.read(e.local_offset, 30);
    if (le32(h.data()) != 0x04034b50u)
      fail("record '" + e.name + "' has a bad local header offset: the file is corrupted");
    const uint64_t data = e.local_offset + 30 + le16(&h[26]) + le16(&h[28]);
    if (data > cd_offset_ || e.compressed_size > cd_offset_ - data)
      fail("record '" + e.name + "' extends past the end of the data: truncated or corrupted");
    return data;
  }

  void inflate_entry(const ZipEntry& e, uint64_t data, uint8_t* dst) {
#ifdef STUN_HAVE_ZLIB
    const std::vector<uint8_t> in = file_.read(data, e.compressed_size);
    z_stream zs{};
    if (inflateInit2(&zs, -MAX_WBITS) != Z_OK) fail("zlib initialisation failed");
    zs.next_in = const_cast<Bytef*>(in.data());
    zs.next_out = dst;
    uint64_t in_left = in.size(), out_left = e.size;
    const uint64_t chunk = uint64_t(1) << 30;
    int ret = Z_OK;
    while (ret == Z_OK) {
      if (zs.avail_in == 0 && in_left > 0) {
        zs.avail_in = uInt(std::min(in_left, chunk));
        in_left -= zs.avail_in;
      }
      if (zs.avail_out == 0 && out_left > 0) {
        zs.avail_out = uInt(std::min(out_left, chunk));
        out_left -= zs.avail_out;
      }
      ret = inflate(&zs, Z_NO_FLUSH);
    }
    const uint64_t produced = e.size - out_left - zs.avail_out;
    inflateEnd(&zs);
    if (ret != Z_STREAM_END || produced != e.size)
      fail("record '" + e.name + "' does not decompress to its declared " + std::to_string(e.size) +
           " bytes: the file is corrupted");
#else
    (void)data;
    (void)dst;
    fail("record '" + e.name +
         "' is deflate-compressed, which this build cannot read (built without zlib); "
         "torch.save writes uncompressed records");
#endif
  }

 private:
  InputFile& file_;
  std::vector<ZipEntry> entries_;
  std::unordered_map<std::string, size_t> by_name_;
  uint64_t cd_offset_ = 0;
};

// ---------------------------------------------------------------------------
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
  Object
};

struct Obj {
  Kind kind = Kind::None;
  int64_t i = 0;            // Bool, Int; Storage and Tensor: index into the machine's tables
  double f = 0;             // Float
  std::string s;            // String, Bytes; Global and Object: "module.name"
  std::vector<Obj*> items;  // Tuple, List; Dict: key, value, key, value, ...
};

struct StorageRef {
  std::string key;
  std::string type_name;  // "torch.FloatStorage"
  std::optional<at::ScalarType> dtype;
  int64_t numel = 0;
  const ZipEntry* record = nullptr;
};

struct TensorRef {
  int64_t storage = 0;
  int64_t offset = 0;
  std::vector<int64_t> size, stride;
};

std::optional<at::ScalarType> dtype_of_storage(const std::string& name) {
  static const std::map<std::string, at::ScalarType> types = {
      {"torch.FloatStorage", at::kFloat},      {"torch.DoubleStorage", at::kDouble},
      {"torch.HalfStorage", at::kHalf},        {"torch.BFloat16Storage", at::kBFloat16},
      {"torch.LongStorage", at::kLong},        {"torch.IntStorage", at::kInt},
      {"torch.ShortStorage", at::kShort},      {"torch.CharStorage", at::kChar},
      {"torch.ByteStorage", at::kByte},        {"torch.BoolStorage", at::kBool},
      {"torch.cuda.FloatStorage", at::kFloat}, {"torch.cuda.DoubleStorage", at::kDouble},
      {"torch.cuda.HalfStorage", at::kHalf},   {"torch.cuda.LongStorage", at::kLong},
      {"torch.cuda.IntStorage", at::kInt},     {"torch.cuda.ByteStorage", at::kByte},
      {"torch.cuda.BoolStorage", at::kBool}};
  const auto it = types.find(name);
  if (it == types.end()) return std::nullopt;
  return it->second;
}

// Names of the pickle opcodes (Python's pickletools), for error messages.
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
    case Kind::Object:
      return "an object built by " + o->s;
  }
  return "an unknown object";
}

// A pickle virtual machine for the subset torch.save emits. Nothing is ever
// imported or called: GLOBAL yields a name, REDUCE builds an OrderedDict, a
// tensor description, or an opaque object that only records its callable.
class PickleMachine {
 public:
  PickleMachine(const uint8_t* data, size_t size, ZipArchive& zip, std::string prefix)
      : data_(data), size_(size), zip_(zip), prefix_(std::move(prefix)) {
    none_ = make(Kind::None);
    true_ = make(Kind::Bool);
    true_->i = 1;
    false_ = make(Kind::Bool);
  }

  Obj* run() {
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
          fail(std::string("unsupported pickle opcode ") + (name ? name : "(unknown)") + " (" +
               hex + ") at byte " + std::to_string(op_pos_) + " of data.pkl");
        }
      }
    }
  }

  const std::vector<StorageRef>& storages() const { return storages_; }
  const std::vector<TensorRef>& tensors() const { return tensors_; }

 private:
  [[noreturn]] void fail_at(const std::string& what) const {
    fail(what + " (pickle opcode " + opcode_label() + " at byte " + std::to_string(op_pos_) +
         " of data.pkl)");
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
    const std::string record = prefix_ + "data/" + key;
    s.record = zip_.find(record);
    if (!s.record)
      fail_at("tensor storage '" + key + "' refers to record '" + record +
              "', which is not in the archive");
    if (s.numel < 0) fail_at("storage '" + key + "' has a negative element count");
    if (s.dtype) {
      const uint64_t elem = at::elementSize(*s.dtype);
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
  ZipArchive& zip_;
  std::string prefix_;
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
};

// ---------------------------------------------------------------------------
// Tensors: storages read once, each tensor a contiguous copy it owns.

std::string shape_text(const std::vector<int64_t>& v) {
  std::string out = "[";
  for (size_t k = 0; k < v.size(); ++k) out += (k ? ", " : "") + std::to_string(v[k]);
  return out + "]";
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
    const auto options = at::TensorOptions().dtype(*s.dtype);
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
    at::Tensor buf = at::empty({s.numel}, at::TensorOptions().dtype(*s.dtype));
    uint8_t* bytes = static_cast<uint8_t*>(buf.data_ptr());
    zip_.read(*s.record, bytes);
    if (*s.dtype == at::kBool) {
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
