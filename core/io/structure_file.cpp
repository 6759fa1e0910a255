#include "core/io/structure_file.h"

#include <hdf5.h>
#include <matio.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <vector>

#include "core/io/hdf5_util.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/isolated.h"

namespace stun {
namespace fs = std::filesystem;
namespace {

constexpr const char* kStructName = "dbStruct";
constexpr const char* kFields[] = {"whichSet",     "dbImageFns",         "utmDb",      "qImageFns",
                                   "utmQ",         "numImages",          "numQueries", "posDistThr",
                                   "posDistSqThr", "nonTrivPosDistSqThr"};
constexpr unsigned kNumFields = sizeof(kFields) / sizeof(kFields[0]);
// zlib (v5 and HDF5 deflate) expands at most ~1032x: a variable claiming more
// memory than this times the file size is damaged, and its data is not read.
constexpr uint64_t kMaxExpansion = 1100;
constexpr size_t kMinMatFileSize = 128;  // the v5/v7.3 text header alone

// ---------------------------------------------------------------------------
// matio plumbing: RAII handles, logging, and one lock because matio's log
// handler and serial HDF5 are process-global.

struct MatCloser {
  void operator()(mat_t* mat) const { Mat_Close(mat); }
};
struct VarFreer {
  void operator()(matvar_t* var) const { Mat_VarFree(var); }
};
using MatFile = std::unique_ptr<mat_t, MatCloser>;
using MatVar = std::unique_ptr<matvar_t, VarFreer>;

// The first error matio reported on this thread since the session began.
thread_local std::string t_matio_message;

void capture_matio_log(int level, char* message) {
  if ((level & (MATIO_LOG_LEVEL_ERROR | MATIO_LOG_LEVEL_CRITICAL)) && message &&
      t_matio_message.empty()) {
    t_matio_message = message;
  }
}

// Scope of one read or write: holds the lock, routes matio's messages to
// capture_matio_log instead of stderr (its default handler aborts on some
// errors), and silences HDF5's error printing, putting it back afterwards so
// other HDF5 users see no change.
class MatioSession {
 public:
  MatioSession() : lock_(mutex()) {
    // quiet_ saved HDF5's handler first: matio's log setup also replaces it.
    static std::once_flag once;
    std::call_once(once, [] { Mat_LogInitFunc("stun", &capture_matio_log); });
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    t_matio_message.clear();
  }
  MatioSession(const MatioSession&) = delete;
  MatioSession& operator=(const MatioSession&) = delete;

 private:
  static std::mutex& mutex() {
    static std::mutex m;
    return m;
  }
  std::lock_guard<std::mutex> lock_;
  hdf5::QuietHdf5 quiet_;
};

// " (matio: ...)" when matio said why, else "".
std::string matio_reason() {
  std::string message = t_matio_message;
  while (!message.empty() && (message.back() == '\n' || message.back() == ' ')) message.pop_back();
  const size_t newline = message.find('\n');
  if (newline != std::string::npos) message = message.substr(0, newline);
  return message.empty() ? "" : " (matio: " + message + ")";
}

// ---------------------------------------------------------------------------
// Text: MATLAB chars are UTF-16 code units (v7.3, and v5 as miUINT16/miUTF16)
// or bytes (v5 miUTF8/miUINT8); the project keeps UTF-8 strings.

void append_utf8(std::string& out, uint32_t cp) {
  if (cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) cp = 0xFFFD;
  if (cp < 0x80) {
    out += char(cp);
  } else if (cp < 0x800) {
    out += char(0xC0 | (cp >> 6));
    out += char(0x80 | (cp & 0x3F));
  } else if (cp < 0x10000) {
    out += char(0xE0 | (cp >> 12));
    out += char(0x80 | ((cp >> 6) & 0x3F));
    out += char(0x80 | (cp & 0x3F));
  } else {
    out += char(0xF0 | (cp >> 18));
    out += char(0x80 | ((cp >> 12) & 0x3F));
    out += char(0x80 | ((cp >> 6) & 0x3F));
    out += char(0x80 | (cp & 0x3F));
  }
}

std::string utf16_to_utf8(const std::vector<uint16_t>& units) {
  std::string out;
  for (size_t i = 0; i < units.size(); ++i) {
    uint32_t cp = units[i];
    const bool high = cp >= 0xD800 && cp <= 0xDBFF;
    if (high && i + 1 < units.size() && units[i + 1] >= 0xDC00 && units[i + 1] <= 0xDFFF) {
      cp = 0x10000 + ((cp - 0xD800) << 10) + (units[++i] - 0xDC00);
    }
    append_utf8(out, cp);  // a lone surrogate becomes U+FFFD
  }
  return out;
}

// Invalid UTF-8 sequences become U+FFFD.
std::vector<uint16_t> utf8_to_utf16(const std::string& text) {
  std::vector<uint16_t> out;
  const auto* s = reinterpret_cast<const unsigned char*>(text.data());
  const size_t n = text.size();
  for (size_t i = 0; i < n;) {
    const unsigned char lead = s[i];
    // Continuation bytes after the lead byte; 4 marks an invalid lead byte.
    size_t extra = lead < 0x80           ? 0
                   : (lead >> 5) == 0x6  ? 1
                   : (lead >> 4) == 0xE  ? 2
                   : (lead >> 3) == 0x1E ? 3
                                         : 4;
    uint32_t cp = 0xFFFD;
    bool valid = extra < 4 && i + extra < n;
    if (valid) {
      uint32_t value = extra == 0 ? lead : lead & (0x3Fu >> extra);
      for (size_t k = 1; valid && k <= extra; ++k) {
        valid = (s[i + k] & 0xC0) == 0x80;
        value = (value << 6) | (s[i + k] & 0x3F);
      }
      if (valid) cp = value;
    }
    if (!valid) extra = 0;  // skip the bad byte alone
    if (cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) cp = 0xFFFD;
    if (cp >= 0x10000) {
      cp -= 0x10000;
      out.push_back(uint16_t(0xD800 + (cp >> 10)));
      out.push_back(uint16_t(0xDC00 + (cp & 0x3FF)));
    } else {
      out.push_back(uint16_t(cp));
    }
    i += extra + 1;
  }
  return out;
}

void trim_right(std::string& s) {
  while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
}

// ---------------------------------------------------------------------------
// Reading dbStruct's fields.

std::string dims_string(const matvar_t* v) {
  std::string out;
  for (int i = 0; i < v->rank; ++i) out += (i ? "x" : "") + std::to_string(v->dims[i]);
  return out.empty() ? "0x0" : out;
}

const char* class_name(const matvar_t* v) {
  switch (v->class_type) {
    case MAT_C_EMPTY:
      return "empty";
    case MAT_C_CELL:
      return "cell";
    case MAT_C_STRUCT:
      return "struct";
    case MAT_C_OBJECT:
      return "object";
    case MAT_C_CHAR:
      return "char";
    case MAT_C_SPARSE:
      return "sparse";
    case MAT_C_DOUBLE:
      return "double";
    case MAT_C_SINGLE:
      return "single";
    case MAT_C_INT8:
      return "int8";
    case MAT_C_UINT8:
      return "uint8";
    case MAT_C_INT16:
      return "int16";
    case MAT_C_UINT16:
      return "uint16";
    case MAT_C_INT32:
      return "int32";
    case MAT_C_UINT32:
      return "uint32";
    case MAT_C_INT64:
      return "int64";
    case MAT_C_UINT64:
      return "uint64";
    case MAT_C_FUNCTION:
      return "function";
    default:
      return "opaque";
  }
}

std::string describe(const matvar_t* v) { return dims_string(v) + " " + class_name(v); }

size_t numel(const matvar_t* v) {
  size_t n = 1;
  for (int i = 0; i < v->rank; ++i) {
    if (__builtin_mul_overflow(n, v->dims[i], &n)) return SIZE_MAX;
  }
  return v->rank > 0 ? n : 0;
}

bool is_vector(const matvar_t* v) { return v->rank == 2 && (v->dims[0] <= 1 || v->dims[1] <= 1); }

// Reads the fields of one dbStruct; `file` prefixes every message.
class StructReader {
 public:
  StructReader(matvar_t* db, std::string file) : db_(db), file_(std::move(file)) {}

  matvar_t* field(const char* name) const {
    matvar_t* v = Mat_VarGetStructFieldByName(db_, name, 0);
    if (!v) fail(std::string(kStructName) + " has no field '" + name + "'");
    return v;
  }

  [[noreturn]] void fail(const std::string& problem) const {
    throw StunError(file_ + ": " + problem);
  }
  [[noreturn]] void fail(const char* field, const std::string& problem) const {
    fail(std::string(kStructName) + "." + field + " " + problem);
  }

  // Checks `v` holds numel(v) elements of its declared size before use.
  void require_data(const matvar_t* v, const std::string& what) const {
    const size_t n = numel(v);
    if (n == 0) return;
    size_t bytes = 0;
    if (v->data == nullptr || v->data_size <= 0 ||
        __builtin_mul_overflow(n, size_t(v->data_size), &bytes) || v->nbytes < bytes) {
      fail(what + " could not be read (damaged file?)");
    }
  }

  // Characters first, first+stride, ... (count of them) of a char array.
  std::string chars(const matvar_t* v, size_t first, size_t stride, size_t count,
                    const std::string& what) const {
    require_data(v, what);
    std::vector<uint16_t> units;
    std::string bytes;
    for (size_t k = 0; k < count; ++k) {
      const size_t i = first + k * stride;
      switch (v->data_size) {
        case 1:
          bytes += static_cast<const char*>(v->data)[i];
          break;
        case 2:
          units.push_back(static_cast<const uint16_t*>(v->data)[i]);
          break;
        case 4: {
          std::string one;
          append_utf8(one, static_cast<const uint32_t*>(v->data)[i]);
          bytes += one;
          break;
        }
        default:
          fail(what + " has characters of " + std::to_string(v->data_size) + " bytes");
      }
    }
    return v->data_size == 2 ? utf16_to_utf8(units) : bytes;
  }

  // A char row (or column) as one string.
  std::string text(const matvar_t* v, const std::string& what) const {
    if (numel(v) == 0) return "";
    if (v->class_type != MAT_C_CHAR || !is_vector(v)) {
      fail(what + " is a " + describe(v) + ", expected a char row");
    }
    std::string s = chars(v, 0, 1, numel(v), what);
    while (!s.empty() && s.back() == '\0') s.pop_back();
    return s;
  }

  // Image names: a cell array of char rows, N x 1 or 1 x N, or an N x L char
  // matrix whose rows are right-padded with spaces or NULs.
  std::vector<std::string> names(const char* name) const {
    const matvar_t* v = field(name);
    const std::string what = std::string(kStructName) + "." + name;
    std::vector<std::string> out;
    if (v->class_type == MAT_C_CELL) {
      if (!is_vector(v)) fail(name, "is a " + describe(v) + ", expected an Nx1 or 1xN cell");
      const size_t n = numel(v);
      if (n > size_t(INT32_MAX)) fail(name, "has too many cells");
      for (size_t i = 0; i < n; ++i) {
        const std::string where = what + "{" + std::to_string(i + 1) + "}";
        const matvar_t* cell = Mat_VarGetCell(const_cast<matvar_t*>(v), int(i));
        if (!cell) fail(where + " could not be read (damaged file?)");
        out.push_back(text(cell, where));
      }
    } else if (v->class_type == MAT_C_CHAR && v->rank == 2) {
      const size_t rows = v->dims[0], length = v->dims[1];
      for (size_t r = 0; r < rows; ++r) {
        std::string s = chars(v, r, rows, length, what);  // column-major: row r is strided
        trim_right(s);
        out.push_back(std::move(s));
      }
    } else if (numel(v) != 0) {
      fail(name, "is a " + describe(v) + ", expected a cell array of char or a char matrix");
    }
    return out;
  }

  double number(const matvar_t* v, size_t i) const {
    switch (v->class_type) {
      case MAT_C_DOUBLE:
        return static_cast<const double*>(v->data)[i];
      case MAT_C_SINGLE:
        return static_cast<const float*>(v->data)[i];
      case MAT_C_INT8:
        return static_cast<const int8_t*>(v->data)[i];
      case MAT_C_UINT8:
        return static_cast<const uint8_t*>(v->data)[i];
      case MAT_C_INT16:
        return static_cast<const int16_t*>(v->data)[i];
      case MAT_C_UINT16:
        return static_cast<const uint16_t*>(v->data)[i];
      case MAT_C_INT32:
        return static_cast<const int32_t*>(v->data)[i];
      case MAT_C_UINT32:
        return static_cast<const uint32_t*>(v->data)[i];
      case MAT_C_INT64:
        return double(static_cast<const int64_t*>(v->data)[i]);
      case MAT_C_UINT64:
        return double(static_cast<const uint64_t*>(v->data)[i]);
      default:
        return 0.0;  // callers check is_numeric first
    }
  }

  bool is_numeric(const matvar_t* v) const {
    return v->class_type >= MAT_C_DOUBLE && v->class_type <= MAT_C_UINT64 && !v->isComplex;
  }

  double scalar(const char* name) const {
    const matvar_t* v = field(name);
    if (!is_numeric(v) || numel(v) != 1) fail(name, "is a " + describe(v) + ", expected a scalar");
    require_data(v, std::string(kStructName) + "." + name);
    return number(v, 0);
  }

  // UTM positions: 2 x N (easting; northing) as NetVLAD writes them, or N x 2
  // as some re-exports do (N != 2). Returns N x 2.
  MatrixD positions(const char* name, size_t expected, const char* names_field) const {
    const matvar_t* v = field(name);
    if (!is_numeric(v) || v->rank != 2) {
      fail(name, "is a " + describe(v) + ", expected a 2xN real matrix");
    }
    if (numel(v) == 0 && expected == 0) return MatrixD(0, 2);
    const bool two_by_n = v->dims[0] == 2;
    if (!two_by_n && v->dims[1] != 2) fail(name, "has shape " + dims_string(v) + ", expected 2xN");
    const size_t n = two_by_n ? v->dims[1] : v->dims[0];
    if (n != expected) {
      fail(name, "has " + std::to_string(n) + " positions but " + kStructName + "." + names_field +
                     " has " + std::to_string(expected) + " names");
    }
    require_data(v, std::string(kStructName) + "." + name);
    MatrixD utm(int64_t(n), 2);
    for (size_t i = 0; i < n; ++i) {
      for (size_t c = 0; c < 2; ++c) {
        // Column-major: element (row, col) of an R x C matrix is at row + col * R.
        utm(int64_t(i), int64_t(c)) = number(v, two_by_n ? c + i * 2 : i + c * n);
      }
    }
    return utm;
  }

  void check_count(const char* name, size_t count, const char* names_field) const {
    const double value = scalar(name);
    if (value != double(count)) {
      std::ostringstream shown;
      shown << value;
      fail(name, "is " + shown.str() + " but " + kStructName + "." + names_field + " has " +
                     std::to_string(count) + " names");
    }
  }

 private:
  matvar_t* db_;
  std::string file_;
};

// "pitts30k_test" -> "pitts30k".
std::string dataset_name_from_stem(std::string stem) {
  for (const char* suffix : {"_train", "_val", "_test"}) {
    const size_t n = std::strlen(suffix);
    if (stem.size() > n && stem.compare(stem.size() - n, n, suffix) == 0) {
      return stem.substr(0, stem.size() - n);
    }
  }
  return stem;
}

std::vector<std::string> variable_names(mat_t* mat) {
  size_t n = 0;
  char** names = Mat_GetDir(mat, &n);  // owned by mat
  std::vector<std::string> out;
  for (size_t i = 0; names && i < n; ++i) {
    if (names[i]) out.emplace_back(names[i]);
  }
  return out;
}

std::string join(const std::vector<std::string>& items) {
  std::string out;
  for (const std::string& item : items) out += (out.empty() ? "" : ", ") + item;
  return out.empty() ? "none" : out;
}

MatFile open_for_reading(const fs::path& path) {
  const std::string file = path.string();
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    // stun synth writes its structure files under pending names until the
    // whole dataset is rendered.
    if (fs::exists(path.parent_path() / ("." + path.filename().string() + ".pending"), ec))
      throw StunError(file +
                      ": does not exist: the stun synth that makes it was interrupted before "
                      "the dataset was whole; run it again");
    throw StunError(file + ": file does not exist");
  }
  if (!fs::is_regular_file(path, ec)) throw StunError(file + ": not a regular file");
  const auto size = fs::file_size(path, ec);
  if (ec || size < kMinMatFileSize) {
    throw StunError(file + ": not a MATLAB .mat file (too short: " + std::to_string(size) +
                    " bytes)");
  }
  MatFile mat(Mat_Open(file.c_str(), MAT_ACC_RDONLY));
  if (!mat) throw StunError(file + ": not a MATLAB v5 or v7.3 .mat file" + matio_reason());
  const mat_ft version = Mat_GetVersion(mat.get());
  if (version != MAT_FT_MAT5 && version != MAT_FT_MAT73) {
    throw StunError(file + ": not a MATLAB v5 or v7.3 .mat file (a MATLAB v4 file, or damaged)");
  }
  // matio opens a v7.3 file whose HDF5 part is damaged without complaint.
  if (version == MAT_FT_MAT73) {
    const hdf5::Hid h5(H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
    if (!h5) {
      throw StunError(file +
                      ": not a MATLAB v5 or v7.3 .mat file (its header says v7.3 but the "
                      "HDF5 data cannot be opened: truncated or damaged)");
    }
  }
  return mat;
}

// Reads dbStruct in two passes: the sizes the file claims (info pass) are
// checked against the file's size before matio reads and allocates the data.
// matio's info pass itself allocates cell arrays from the claimed sizes; there
// only calloc refusing absurd requests bounds it.
MatVar read_db_struct(mat_t* mat, const fs::path& path) {
  const std::string file = path.string();
  MatVar info(Mat_VarReadInfo(mat, kStructName));
  if (!info) {
    const std::vector<std::string> vars = variable_names(mat);
    if (std::find(vars.begin(), vars.end(), kStructName) == vars.end()) {
      throw StunError(file + ": no variable '" + kStructName + "' (variables: " + join(vars) + ")");
    }
    throw StunError(file + ": cannot read " + kStructName + " (damaged file?)" + matio_reason());
  }
  std::error_code ec;
  const uint64_t limit = uint64_t(fs::file_size(path, ec)) * kMaxExpansion + (1u << 20);
  if (Mat_VarGetSize(info.get()) > limit) {
    throw StunError(file + ": " + kStructName + " claims " +
                    std::to_string(Mat_VarGetSize(info.get())) +
                    " bytes, far more than the file could hold (damaged file?)");
  }
  info.reset();
  MatVar db(Mat_VarRead(mat, kStructName));
  if (!db) {
    throw StunError(file + ": cannot read " + kStructName + " (damaged file?)" + matio_reason());
  }
  if (db->class_type != MAT_C_STRUCT) {
    throw StunError(file + ": " + kStructName + " is a " + describe(db.get()) +
                    ", expected a struct");
  }
  if (numel(db.get()) != 1) {
    throw StunError(file + ": " + kStructName + " is a " + dims_string(db.get()) +
                    " struct array, expected a single struct");
  }
  return db;
}

// ---------------------------------------------------------------------------
// Writing.

MatVar make_double(double value) {
  size_t dims[2] = {1, 1};
  return MatVar(Mat_VarCreate(nullptr, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, &value, 0));
}

// An N x 2 row-major matrix has the memory layout of MATLAB's column-major
// 2 x N, so utm.data is written as is.
MatVar make_positions(const MatrixD& utm) {
  size_t dims[2] = {2, size_t(utm.rows)};
  return MatVar(Mat_VarCreate(nullptr, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims,
                              const_cast<double*>(utm.data.data()), 0));
}

// Rows of text as an R x L char matrix, right-padded with spaces. v5 stores
// ASCII as UTF-8 bytes (read directly by MATLAB and scipy); v7.3, and any
// non-ASCII text, stores UTF-16 code units, MATLAB's own char type.
MatVar make_char_matrix(const std::vector<std::string>& rows, MatVersion version) {
  std::vector<std::vector<uint16_t>> units;
  size_t length = 0;
  bool ascii = true;
  for (const std::string& row : rows) {
    units.push_back(utf8_to_utf16(row));
    length = std::max(length, units.back().size());
    for (uint16_t u : units.back()) ascii = ascii && u < 0x80;
  }
  const size_t n = rows.size();
  std::vector<uint16_t> wide(n * length, uint16_t(' '));
  for (size_t r = 0; r < n; ++r) {
    for (size_t c = 0; c < units[r].size(); ++c) wide[r + c * n] = units[r][c];
  }
  size_t dims[2] = {n, length};
  if (length == 0 && n == 1) dims[0] = 0;  // '' is 0x0 in MATLAB
  if (version == MatVersion::V5 && ascii) {
    std::vector<uint8_t> narrow(wide.begin(), wide.end());
    return MatVar(Mat_VarCreate(nullptr, MAT_C_CHAR, MAT_T_UTF8, 2, dims, narrow.data(), 0));
  }
  return MatVar(Mat_VarCreate(nullptr, MAT_C_CHAR, MAT_T_UINT16, 2, dims, wide.data(), 0));
}

MatVar make_text(const std::string& text, MatVersion version) {
  return make_char_matrix({text}, version);
}

MatVar make_names(const std::vector<std::string>& names, MatVersion version, NameStorage storage) {
  if (storage == NameStorage::CharMatrix) return make_char_matrix(names, version);
  STUN_CHECK(names.size() <= size_t(INT32_MAX), "too many names for a MATLAB cell");
  size_t dims[2] = {names.size(), 1};
  MatVar cell(Mat_VarCreate(nullptr, MAT_C_CELL, MAT_T_CELL, 2, dims, nullptr, 0));
  if (!cell) return cell;
  for (size_t i = 0; i < names.size(); ++i) {
    MatVar text = make_text(names[i], version);
    if (!text) return nullptr;
    Mat_VarSetCell(cell.get(), int(i), text.release());  // the cell owns it now
  }
  return cell;
}

// Builds dbStruct with the ten fields in NetVLAD's order.
MatVar make_db_struct(const PlaceDataset& d, MatVersion version, NameStorage storage,
                      const std::string& file) {
  size_t dims[2] = {1, 1};
  MatVar db(
      Mat_VarCreateStruct(kStructName, 2, dims, const_cast<const char**>(kFields), kNumFields));
  if (!db) throw StunError(file + ": cannot create " + kStructName + matio_reason());
  MatVar values[kNumFields] = {
      make_text(d.split, version),
      make_names(d.db_images, version, storage),
      make_positions(d.utm_db),
      make_names(d.q_images, version, storage),
      make_positions(d.utm_q),
      make_double(double(d.num_db())),
      make_double(double(d.num_queries())),
      make_double(d.pos_dist_thr),
      make_double(d.pos_dist_sq_thr),
      make_double(d.non_triv_pos_dist_sq_thr),
  };
  for (unsigned i = 0; i < kNumFields; ++i) {
    if (!values[i]) {
      throw StunError(file + ": cannot create " + kStructName + "." + kFields[i] + matio_reason());
    }
    MatVar previous(Mat_VarSetStructFieldByName(db.get(), kFields[i], 0, values[i].release()));
  }
  return db;
}

}  // namespace

namespace {

PlaceDataset read_structure_file_here(const fs::path& path) {
  const MatioSession session;
  const std::string file = path.string();
  MatFile mat = open_for_reading(path);
  MatVar db = read_db_struct(mat.get(), path);
  const StructReader s(db.get(), file);
  for (const char* name : kFields) s.field(name);  // report a missing field first

  PlaceDataset d;
  d.name = dataset_name_from_stem(path.stem().string());
  d.split = s.text(s.field("whichSet"), std::string(kStructName) + ".whichSet");
  d.db_images = s.names("dbImageFns");
  d.q_images = s.names("qImageFns");
  d.utm_db = s.positions("utmDb", d.db_images.size(), "dbImageFns");
  d.utm_q = s.positions("utmQ", d.q_images.size(), "qImageFns");
  s.check_count("numImages", d.db_images.size(), "dbImageFns");
  s.check_count("numQueries", d.q_images.size(), "qImageFns");
  d.pos_dist_thr = s.scalar("posDistThr");
  d.pos_dist_sq_thr = s.scalar("posDistSqThr");
  d.non_triv_pos_dist_sq_thr = s.scalar("nonTrivPosDistSqThr");
  validate_dataset(d, file);
  return d;
}

}  // namespace

PlaceDataset read_structure_file(const fs::path& path) {
  // libmatio trusts the file's structure (nesting, declared counts) and can
  // crash or allocate without bound on a damaged one: the file is read in a
  // child process first, so that such a crash becomes a message.
  std::error_code ec;
  const uint64_t size = fs::file_size(path, ec);
  IsolationLimits limits;
  limits.extra_memory_bytes = (uint64_t(1) << 30) + (ec ? 0 : 32 * size);
  run_isolated(
      path.string(), "libmatio", [&] { (void)read_structure_file_here(path); }, limits);
  return read_structure_file_here(path);
}

void write_structure_file(const fs::path& path, const PlaceDataset& d, MatVersion version,
                          NameStorage names) {
  const std::string file = path.string();
  validate_dataset(d, file);
  const MatioSession session;
  write_atomically(path, [&](const fs::path& tmp) {
    MatVar db = make_db_struct(d, version, names, file);
    const mat_ft format = version == MatVersion::V73 ? MAT_FT_MAT73 : MAT_FT_MAT5;
    // A fixed header text instead of matio's default "Created on: <date>",
    // so the same dataset always gives the same bytes.
    const char* header = version == MatVersion::V73
                             ? "MATLAB 7.3 MAT-file, Platform: GLNXA64, Created by: STUN Studio"
                             : "MATLAB 5.0 MAT-file, Platform: GLNXA64, Created by: STUN Studio";
    MatFile mat(Mat_CreateVer(tmp.c_str(), header, format));
    if (!mat) throw StunError(file + ": cannot create the file" + matio_reason());
    if (Mat_VarWrite(mat.get(), db.get(), MAT_COMPRESSION_ZLIB) != 0) {
      throw StunError(file + ": cannot write " + kStructName + matio_reason());
    }
    if (Mat_Close(mat.release()) != 0) {
      throw StunError(file + ": cannot finish writing" + matio_reason());
    }
  });
}

}  // namespace stun
