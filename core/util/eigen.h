#pragma once
// Eigen views of the engine's matrices (core/util/matrix.h): row-major maps
// over their storage, no copy. Included only where Eigen is the natural tool
// (per-row reductions, the MLS score, rank correlation, UTM geometry), so
// Eigen's headers stay out of the widely included matrix.h.

#include <Eigen/Core>

#include "core/util/matrix.h"

namespace stun {

template <class T>
using RowMajorMatrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

template <class T>
Eigen::Map<const RowMajorMatrix<T>> eigen_map(const Matrix<T>& m) {
  return {m.data.data(), Eigen::Index(m.rows), Eigen::Index(m.cols)};
}

template <class T>
Eigen::Map<RowMajorMatrix<T>> eigen_map(Matrix<T>& m) {
  return {m.data.data(), Eigen::Index(m.rows), Eigen::Index(m.cols)};
}

// Row `r` of `m` as a row vector.
template <class T>
auto eigen_row(const Matrix<T>& m, int64_t r) {
  return Eigen::Map<const Eigen::Matrix<T, 1, Eigen::Dynamic>>(m.row(r), Eigen::Index(m.cols));
}

// `n` contiguous values at `p` as a column vector.
template <class T>
auto eigen_vector(const T* p, int64_t n) {
  return Eigen::Map<const Eigen::Matrix<T, Eigen::Dynamic, 1>>(p, Eigen::Index(n));
}

}  // namespace stun
