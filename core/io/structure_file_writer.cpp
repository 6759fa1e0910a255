// The structure file's writer (structure_file_internal.h): dbStruct built
// as matio variables, names as a cell array or a char matrix.

#include <algorithm>
#include <string>
#include <vector>

#include "core/io/structure_file_internal.h"
#include "core/util/error.h"

namespace stun::structure_file {
namespace {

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
  STUN_CHECK_LE(names.size(), size_t(INT32_MAX), "too many names for a MATLAB cell");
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

}  // namespace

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

}  // namespace stun::structure_file
