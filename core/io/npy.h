#pragma once
// NumPy .npy arrays (format 1.0/2.0/3.0, little-endian, C order), as other
// VPR tools export descriptors and positions.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/util/matrix.h"

namespace stun {

struct NpyHeader {
  std::string descr;  // "<f4", "<f8", "<i8", ...
  bool fortran_order = false;
  std::vector<int64_t> shape;
  int64_t data_offset = 0;  // bytes before the data
};

// Parses the header only; throws StunError naming the file on a bad header.
NpyHeader read_npy_header(const std::filesystem::path& path);

// Reads a 2-D float32/float64 array as float32 (a 1-D array of length N is
// read as N x 1). Throws StunError naming the file and the problem: wrong
// dtype, rank, Fortran order, big-endian, or a truncated file.
MatrixF read_npy_f32(const std::filesystem::path& path);
// Same, as float64.
MatrixD read_npy_f64(const std::filesystem::path& path);

// Atomic writers (format 1.0, '<f4' / '<f8' / '<i8').
void write_npy(const std::filesystem::path& path, const MatrixF& m);
void write_npy(const std::filesystem::path& path, const MatrixD& m);
void write_npy(const std::filesystem::path& path, const MatrixI64& m);

}  // namespace stun
