#include "core/io/npy.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <limits>
#include <type_traits>

#include "core/util/atomic_file.h"
#include "core/util/error.h"

// Data is read and written as raw bytes: the formats we accept are
// little-endian, so the host must be too.
static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "npy I/O assumes a little-endian host");

namespace stun {
namespace fs = std::filesystem;
namespace {

constexpr char kMagic[] = "\x93NUMPY";
constexpr size_t kMagicSize = 6;
// numpy itself refuses headers over 10000 bytes unless told otherwise; a 2-D
// array's header is under 128 bytes, so anything past this is a damaged file.
constexpr int64_t kMaxHeaderSize = 64 * 1024;
// Guards the literal parser against "((((((...": real headers nest twice.
constexpr int kMaxNesting = 16;

[[noreturn]] void fail(const fs::path& path, const std::string& problem) {
  throw StunError(path.string() + ": " + problem);
}

bool is_one_of(char c, const char* set) { return c != '\0' && std::strchr(set, c) != nullptr; }

// ---------------------------------------------------------------------------
// The header is a Python dict literal, e.g.
//   {'descr': '<f4', 'fortran_order': False, 'shape': (100, 64), }
// This is a parser for the small subset of Python literals numpy writes.

struct PyValue {
  enum class Kind { kString, kBool, kInt, kNone, kSequence };
  Kind kind = Kind::kNone;
  std::string text;            // kString
  bool flag = false;           // kBool
  int64_t number = 0;          // kInt
  std::vector<PyValue> items;  // kSequence (tuple or list)
};

class PyLiteralParser {
 public:
  PyLiteralParser(const std::string& text, const fs::path& path) : text_(text), path_(path) {}

  // Parses "{key: value, ...}" and returns the pairs in order.
  std::vector<std::pair<std::string, PyValue>> parse_dict() {
    std::vector<std::pair<std::string, PyValue>> out;
    expect('{');
    while (true) {
      skip_space();
      if (peek() == '}') break;
      PyValue key = parse_value(1);
      if (key.kind != PyValue::Kind::kString) error("dict key is not a string");
      expect(':');
      out.emplace_back(key.text, parse_value(1));
      skip_space();
      if (peek() == ',') {
        ++pos_;
        continue;
      }
      if (peek() != '}') error("expected ',' or '}'");
    }
    ++pos_;
    skip_space();
    if (pos_ != text_.size()) error("unexpected text after the dict");
    return out;
  }

 private:
  PyValue parse_value(int depth) {
    if (depth > kMaxNesting) error("nesting too deep");
    skip_space();
    const char c = peek();
    if (c == '\'' || c == '"') return parse_string();
    if (c == '(' || c == '[') return parse_sequence(depth);
    if (c == '-' || (c >= '0' && c <= '9')) return parse_int();
    if (c == 'T' || c == 'F' || c == 'N') return parse_word();
    error("unexpected character");
  }

  PyValue parse_string() {
    const char quote = text_[pos_++];
    PyValue v;
    v.kind = PyValue::Kind::kString;
    while (pos_ < text_.size() && text_[pos_] != quote) {
      if (text_[pos_] == '\\' && pos_ + 1 < text_.size()) ++pos_;
      v.text += text_[pos_++];
    }
    if (pos_ >= text_.size()) error("unterminated string");
    ++pos_;
    return v;
  }

  PyValue parse_sequence(int depth) {
    const char close = text_[pos_++] == '(' ? ')' : ']';
    PyValue v;
    v.kind = PyValue::Kind::kSequence;
    while (true) {
      skip_space();
      if (peek() == close) break;
      v.items.push_back(parse_value(depth + 1));
      skip_space();
      if (peek() == ',') {
        ++pos_;
        continue;
      }
      if (peek() != close) error(std::string("expected ',' or '") + close + "'");
    }
    ++pos_;
    return v;
  }

  PyValue parse_int() {
    PyValue v;
    v.kind = PyValue::Kind::kInt;
    const bool negative = text_[pos_] == '-';
    if (negative) ++pos_;
    if (pos_ >= text_.size() || text_[pos_] < '0' || text_[pos_] > '9') error("bad number");
    uint64_t magnitude = 0;
    while (pos_ < text_.size() && text_[pos_] >= '0' && text_[pos_] <= '9') {
      const uint64_t digit = uint64_t(text_[pos_++] - '0');
      if (magnitude > (uint64_t(std::numeric_limits<int64_t>::max()) - digit) / 10) {
        error("number too large");
      }
      magnitude = magnitude * 10 + digit;
    }
    if (pos_ < text_.size() && (text_[pos_] == 'L' || text_[pos_] == 'l')) ++pos_;  // Python 2
    v.number = negative ? -int64_t(magnitude) : int64_t(magnitude);
    return v;
  }

  PyValue parse_word() {
    PyValue v;
    for (const char* word : {"True", "False", "None"}) {
      const size_t n = std::strlen(word);
      if (text_.compare(pos_, n, word) == 0) {
        pos_ += n;
        v.kind = word[0] == 'N' ? PyValue::Kind::kNone : PyValue::Kind::kBool;
        v.flag = word[0] == 'T';
        return v;
      }
    }
    error("unknown word");
  }

  void expect(char c) {
    skip_space();
    if (peek() != c) error(std::string("expected '") + c + "'");
    ++pos_;
  }
  void skip_space() {
    while (pos_ < text_.size() && is_one_of(text_[pos_], " \t\r\n")) ++pos_;
  }
  char peek() const { return pos_ < text_.size() ? text_[pos_] : '\0'; }

  [[noreturn]] void error(const std::string& what) const {
    const std::string near = text_.substr(std::min(pos_, text_.size()), 20);
    fail(path_, "cannot parse the header (" + what + " at offset " + std::to_string(pos_) +
                    ", near '" + near + "')");
  }

  const std::string& text_;
  const fs::path& path_;
  size_t pos_ = 0;
};

// ---------------------------------------------------------------------------

uint32_t read_le(const unsigned char* bytes, int count) {
  uint32_t value = 0;
  for (int i = count - 1; i >= 0; --i) value = (value << 8) | bytes[i];
  return value;
}

std::string shape_string(const std::vector<int64_t>& shape) {
  if (shape.empty()) return "()";
  std::string out;
  for (size_t i = 0; i < shape.size(); ++i) out += (i ? "x" : "") + std::to_string(shape[i]);
  return out;
}

NpyHeader header_from_dict(const std::vector<std::pair<std::string, PyValue>>& dict,
                           const fs::path& path) {
  NpyHeader header;
  bool has_descr = false, has_order = false, has_shape = false;
  for (const auto& [key, value] : dict) {
    if (key == "descr") {
      if (value.kind == PyValue::Kind::kSequence) {
        fail(path, "structured dtype is not supported, expected float32 or float64");
      }
      if (value.kind != PyValue::Kind::kString) fail(path, "header 'descr' is not a string");
      header.descr = value.text;
      has_descr = true;
    } else if (key == "fortran_order") {
      if (value.kind != PyValue::Kind::kBool) fail(path, "header 'fortran_order' is not a bool");
      header.fortran_order = value.flag;
      has_order = true;
    } else if (key == "shape") {
      if (value.kind != PyValue::Kind::kSequence) fail(path, "header 'shape' is not a tuple");
      for (const PyValue& dim : value.items) {
        if (dim.kind != PyValue::Kind::kInt || dim.number < 0) {
          fail(path, "header 'shape' holds something other than sizes >= 0");
        }
        header.shape.push_back(dim.number);
      }
      has_shape = true;
    }
  }
  if (!has_descr) fail(path, "header has no 'descr'");
  if (!has_order) fail(path, "header has no 'fortran_order'");
  if (!has_shape) fail(path, "header has no 'shape'");
  return header;
}

int64_t file_size_or_fail(const fs::path& path) {
  std::error_code ec;
  const auto size = fs::file_size(path, ec);
  if (ec) fail(path, "cannot open: " + ec.message());
  return static_cast<int64_t>(size);
}

std::ifstream open_or_fail(const fs::path& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) fail(path, "cannot open: is a folder");
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, std::string("cannot open: ") + errno_text(errno));
  return in;
}

NpyHeader read_header(std::ifstream& in, const fs::path& path, int64_t file_size) {
  unsigned char preamble[12] = {};
  in.read(reinterpret_cast<char*>(preamble), 8);
  if (in.gcount() < 8 || std::memcmp(preamble, kMagic, kMagicSize) != 0) {
    fail(path, "not a .npy file (no \\x93NUMPY magic)");
  }
  const int major = preamble[6], minor = preamble[7];
  int length_bytes = 0;
  if (major == 1) {
    length_bytes = 2;
  } else if (major == 2 || major == 3) {
    length_bytes = 4;
  } else {
    fail(path, "unsupported .npy format version " + std::to_string(major) + "." +
                   std::to_string(minor) + " (expected 1.0, 2.0 or 3.0)");
  }
  in.read(reinterpret_cast<char*>(preamble + 8), length_bytes);
  if (in.gcount() < length_bytes) fail(path, "file is truncated inside the header");
  const int64_t header_size = read_le(preamble + 8, length_bytes);
  const int64_t preamble_size = 8 + length_bytes;
  if (header_size > kMaxHeaderSize) {
    fail(path, "header length " + std::to_string(header_size) + " exceeds " +
                   std::to_string(kMaxHeaderSize) + " bytes (damaged file?)");
  }
  if (preamble_size + header_size > file_size) {
    fail(path, "file is truncated: header length is " + std::to_string(header_size) +
                   " bytes but only " + std::to_string(file_size - preamble_size) + " follow");
  }
  std::string text(size_t(header_size), '\0');
  in.read(text.data(), header_size);
  if (in.gcount() < header_size) fail(path, "file is truncated inside the header");

  NpyHeader header = header_from_dict(PyLiteralParser(text, path).parse_dict(), path);
  header.data_offset = preamble_size + header_size;
  return header;
}

// A descr such as '<f4' split into its parts; '=', '|' and no prefix mean the
// host's order, which is little-endian.
struct Dtype {
  bool big_endian = false;
  char kind = '?';
  int size = 0;
};

Dtype parse_descr(const std::string& descr) {
  Dtype t;
  size_t i = 0;
  if (!descr.empty() && is_one_of(descr[0], "<>=|")) {
    t.big_endian = descr[0] == '>';
    i = 1;
  }
  if (i >= descr.size()) return t;
  t.kind = descr[i++];
  const std::string digits = descr.substr(i);
  const bool all_digits =
      std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; });
  if (!digits.empty() && digits.size() <= 2 && all_digits) t.size = std::stoi(digits);
  return t;
}

// Converts `count` values of type Src from `in` into `out`, a chunk at a time
// so a float64 file read as float32 never needs twice the memory.
template <class Src, class Dst>
void read_values(std::ifstream& in, size_t count, Dst* out) {
  if constexpr (std::is_same_v<Src, Dst>) {
    in.read(reinterpret_cast<char*>(out), std::streamsize(count * sizeof(Src)));
  } else {
    constexpr size_t kChunk = 1 << 16;
    std::vector<Src> buffer(std::min(count, kChunk));
    for (size_t done = 0; done < count && in;) {
      const size_t n = std::min(kChunk, count - done);
      in.read(reinterpret_cast<char*>(buffer.data()), std::streamsize(n * sizeof(Src)));
      for (size_t k = 0; k < n; ++k) out[done + k] = static_cast<Dst>(buffer[k]);
      done += n;
    }
  }
}

template <class T>
Matrix<T> read_float_matrix(const fs::path& path) {
  std::ifstream in = open_or_fail(path);
  const int64_t file_size = file_size_or_fail(path);
  const NpyHeader header = read_header(in, path, file_size);

  if (header.fortran_order) {
    fail(path, "array is in Fortran order (fortran_order: True); only C order is supported");
  }
  const Dtype dtype = parse_descr(header.descr);
  if (dtype.kind != 'f' || (dtype.size != 4 && dtype.size != 8)) {
    fail(path, "dtype '" + header.descr + "' is not float32 or float64");
  }
  if (dtype.big_endian) {
    fail(path, "dtype '" + header.descr + "' is big-endian; only little-endian is supported");
  }
  if (header.shape.size() != 1 && header.shape.size() != 2) {
    fail(path, "array has rank " + std::to_string(header.shape.size()) + " (shape " +
                   shape_string(header.shape) + "), expected 2 (N x D) or 1 (N)");
  }
  const int64_t rows = header.shape[0];
  const int64_t cols = header.shape.size() == 2 ? header.shape[1] : 1;

  // Sizes come from the file: check them against its length before allocating.
  const int64_t available = file_size - header.data_offset;
  const std::string type_name = dtype.size == 4 ? "float32" : "float64";
  int64_t count = 0, bytes = 0;
  if (__builtin_mul_overflow(rows, cols, &count) ||
      __builtin_mul_overflow(count, int64_t(dtype.size), &bytes) || bytes > available) {
    fail(path, "file is truncated: header says " + std::to_string(rows) + "x" +
                   std::to_string(cols) + " " + type_name + " (" +
                   (bytes > 0 ? std::to_string(bytes) : std::string("too many")) + " bytes) but " +
                   std::to_string(available) + " bytes of data follow");
  }

  // The file's own type: map its data copy-on-write (no zero-fill, no copy
  // from the page cache). Else, or where it cannot be mapped, read it into
  // storage that only the read writes.
  Matrix<T> m;
  if (dtype.size == int(sizeof(T)) && count > 0) {
    m.rows = rows;
    m.cols = cols;
    m.data = Storage<T>::map_file(path, size_t(header.data_offset), size_t(count));
    if (m.data.size() == size_t(count)) return m;
  }
  m = Matrix<T>::uninitialized(rows, cols);
  in.seekg(header.data_offset);
  if (dtype.size == 4) {
    read_values<float>(in, size_t(count), m.data.data());
  } else {
    read_values<double>(in, size_t(count), m.data.data());
  }
  if (!in) fail(path, "read error in the data");
  return m;
}

// The header numpy writes for format 1.0, padded with spaces and a newline so
// the data starts at a multiple of 64 bytes.
std::string make_header(const std::string& descr, int64_t rows, int64_t cols) {
  std::string dict = "{'descr': '" + descr + "', 'fortran_order': False, 'shape': (" +
                     std::to_string(rows) + ", " + std::to_string(cols) + "), }";
  const size_t unpadded = 10 + dict.size() + 1;
  dict.append((64 - unpadded % 64) % 64, ' ');
  dict += '\n';
  STUN_CHECK_LE(dict.size(), size_t(0xFFFF), "npy 1.0 header too long");

  std::string out(kMagic, kMagicSize);
  out += '\x01';
  out += '\x00';
  out += static_cast<char>(dict.size() & 0xFF);
  out += static_cast<char>(dict.size() >> 8);
  return out + dict;
}

template <class T>
void write_matrix(const fs::path& path, const Matrix<T>& m, const std::string& descr) {
  STUN_CHECK_EQ(m.data.size(), size_t(m.rows * m.cols), "matrix data does not match its shape");
  const std::string header = make_header(descr, m.rows, m.cols);
  write_atomically(path, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) fail(path, std::string("cannot write: ") + errno_text(errno));
    out.write(header.data(), std::streamsize(header.size()));
    out.write(reinterpret_cast<const char*>(m.data.data()),
              std::streamsize(m.data.size() * sizeof(T)));
    out.close();
    if (!out) fail(path, std::string("write failed: ") + errno_text(errno));
  });
}

}  // namespace

NpyHeader read_npy_header(const fs::path& path) {
  std::ifstream in = open_or_fail(path);
  return read_header(in, path, file_size_or_fail(path));
}

MatrixF read_npy_f32(const fs::path& path) { return read_float_matrix<float>(path); }
MatrixD read_npy_f64(const fs::path& path) { return read_float_matrix<double>(path); }

void write_npy(const fs::path& path, const MatrixF& m) { write_matrix(path, m, "<f4"); }
void write_npy(const fs::path& path, const MatrixD& m) { write_matrix(path, m, "<f8"); }
void write_npy(const fs::path& path, const MatrixI64& m) { write_matrix(path, m, "<i8"); }

}  // namespace stun
