// The structure file's reader (structure_file_internal.h): opens the .mat
// file, reads dbStruct in two passes and checks each of its ten fields.

#include <hdf5.h>

#include <algorithm>
#include <cstring>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

#include "core/io/structure_file_internal.h"
#include "core/util/error.h"

namespace stun::structure_file {
namespace fs = std::filesystem;
namespace {

// zlib (v5 and HDF5 deflate) expands at most ~1032x: a variable claiming more
// memory than this times the file size is damaged, and its data is not read.
constexpr uint64_t kMaxExpansion = 1100;
constexpr size_t kMinMatFileSize = 128;  // the v5/v7.3 text header alone

void trim_right(std::string& s) {
  while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
}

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

}  // namespace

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

}  // namespace stun::structure_file
