#pragma once
// A dense row-major matrix owning its storage. The engine's interchange type:
// torch tensors stay inside .cpp files so torch headers never spread.

#include <cstdint>
#include <string>
#include <vector>

#include "core/util/storage.h"

namespace stun {

template <class T>
struct Matrix {
  int64_t rows = 0;
  int64_t cols = 0;
  Storage<T> data;  // rows * cols values, row after row

  Matrix() = default;
  Matrix(int64_t r, int64_t c, T fill = T()) : rows(r), cols(c), data(size_t(r * c), fill) {}

  // r x c values left unspecified, for a reader that writes every one.
  static Matrix uninitialized(int64_t r, int64_t c) {
    Matrix m;
    m.rows = r;
    m.cols = c;
    m.data = Storage<T>::uninitialized(size_t(r * c));
    return m;
  }

  T* row(int64_t r) { return data.data() + r * cols; }
  const T* row(int64_t r) const { return data.data() + r * cols; }
  T& operator()(int64_t r, int64_t c) { return data[size_t(r * cols + c)]; }
  const T& operator()(int64_t r, int64_t c) const { return data[size_t(r * cols + c)]; }
  bool empty() const { return rows == 0 || cols == 0; }
  std::string shape() const { return std::to_string(rows) + "x" + std::to_string(cols); }
};

using MatrixF = Matrix<float>;
using MatrixD = Matrix<double>;
using MatrixI64 = Matrix<int64_t>;

}  // namespace stun
