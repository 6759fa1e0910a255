#pragma once
// The storage of a Matrix: a contiguous array of a trivially copyable type,
// on the heap or in a private mapping of a file.
//
// Why not std::vector: a vector zero-fills what it allocates, and on this
// project's machines the zero-fill's page faults, then the copy from the page
// cache, cost more than reading a Pittsburgh30k-sized .npy should (0.35 s for
// 82 MB, against 0.002 s for mapping it; docs/benchmarks.md). A
// Storage can be left uninitialised (for a reader that fills all of it), and
// can map the data of a file copy-on-write, so that reading a descriptor file
// costs no copy and writing to it never touches the file.
//
// It has the part of std::vector's interface the engine uses, and copies deep
// (a copy of a mapped storage is on the heap).

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <initializer_list>
#include <type_traits>
#include <utility>
#include <vector>

namespace stun {

namespace storage_detail {

// Heap blocks are 64-byte aligned (a cache line, and AVX-512's width).
void* allocate(size_t bytes);
void release(void* p);

// A private, copy-on-write mapping of a whole file, populated up front.
// Returns null (and no error) where the file cannot be mapped; the caller
// then reads it instead.
struct Mapping {
  void* base = nullptr;
  size_t length = 0;
};
Mapping map_private(const std::filesystem::path& path);
void unmap(const Mapping& m);

}  // namespace storage_detail

template <class T>
class Storage {
  static_assert(std::is_trivially_copyable_v<T>, "Storage holds trivially copyable values");

 public:
  using value_type = T;
  using iterator = T*;
  using const_iterator = const T*;

  Storage() = default;
  explicit Storage(size_t n, const T& fill = T()) {
    reallocate(n);
    std::fill(ptr_, ptr_ + n, fill);
  }
  Storage(std::initializer_list<T> values) { assign_from(values.begin(), values.size()); }
  Storage(const std::vector<T>& v) { assign_from(v.data(), v.size()); }  // NOLINT: implicit
  Storage(const Storage& o) { assign_from(o.ptr_, o.size_); }
  Storage(Storage&& o) noexcept { take(o); }
  Storage& operator=(const Storage& o) {
    if (this != &o) assign_from(o.ptr_, o.size_);
    return *this;
  }
  Storage& operator=(Storage&& o) noexcept {
    if (this != &o) {
      free_all();
      take(o);
    }
    return *this;
  }
  Storage& operator=(const std::vector<T>& v) {
    assign_from(v.data(), v.size());
    return *this;
  }
  Storage& operator=(std::initializer_list<T> values) {
    assign_from(values.begin(), values.size());
    return *this;
  }
  ~Storage() { free_all(); }

  // `n` values whose contents are unspecified until written.
  static Storage uninitialized(size_t n) {
    Storage s;
    s.reallocate(n);
    return s;
  }

  // `n` values at byte `offset` of `file`, mapped copy-on-write. Empty
  // (size 0) when the file cannot be mapped or is shorter than that; the
  // caller reads it then.
  static Storage map_file(const std::filesystem::path& file, size_t offset, size_t n) {
    Storage s;
    if (n == 0 || offset % alignof(T) != 0) return s;
    const storage_detail::Mapping m = storage_detail::map_private(file);
    if (!m.base) return s;
    if (m.length < offset || (m.length - offset) / sizeof(T) < n) {
      storage_detail::unmap(m);
      return s;
    }
    s.mapping_ = m;
    s.ptr_ = reinterpret_cast<T*>(static_cast<unsigned char*>(m.base) + offset);
    s.size_ = s.capacity_ = n;
    return s;
  }

  T* data() { return ptr_; }
  const T* data() const { return ptr_; }
  size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  bool mapped() const { return mapping_.base != nullptr; }
  T& operator[](size_t i) { return ptr_[i]; }
  const T& operator[](size_t i) const { return ptr_[i]; }
  T* begin() { return ptr_; }
  T* end() { return ptr_ + size_; }
  const T* begin() const { return ptr_; }
  const T* end() const { return ptr_ + size_; }
  T& front() { return ptr_[0]; }
  T& back() { return ptr_[size_ - 1]; }
  const T& front() const { return ptr_[0]; }
  const T& back() const { return ptr_[size_ - 1]; }

  // Keeps the first min(n, size()) values; new ones are value-initialised.
  void resize(size_t n) {
    if (n > capacity_ || mapped()) grow_to(n);
    if (n > size_) std::fill(ptr_ + size_, ptr_ + n, T());
    size_ = n;
  }
  void assign(size_t n, const T& v) {
    if (n > capacity_ || mapped()) reallocate(n);
    std::fill(ptr_, ptr_ + n, v);
    size_ = n;
  }
  template <class It>
  void assign(It first, It last) {
    std::vector<T> tmp(first, last);
    assign_from(tmp.data(), tmp.size());
  }
  // Appends [first, last), which must not point into this storage.
  void append(const T* first, const T* last) {
    const size_t old = size_, add = size_t(last - first);
    if (old + add > capacity_ || mapped()) grow_to(std::max(old + add, 2 * capacity_));
    if (add) std::memcpy(ptr_ + old, first, add * sizeof(T));
    size_ = old + add;
  }
  void push_back(const T& v) { append(&v, &v + 1); }
  void clear() { size_ = 0; }

  std::vector<T> to_vector() const { return std::vector<T>(begin(), end()); }

  friend bool operator==(const Storage& a, const Storage& b) {
    return a.size_ == b.size_ && std::equal(a.begin(), a.end(), b.begin());
  }
  friend bool operator!=(const Storage& a, const Storage& b) { return !(a == b); }
  friend bool operator==(const Storage& a, const std::vector<T>& b) {
    return a.size_ == b.size() && std::equal(a.begin(), a.end(), b.begin());
  }
  friend bool operator==(const std::vector<T>& a, const Storage& b) { return b == a; }

 private:
  void free_all() {
    if (mapped())
      storage_detail::unmap(mapping_);
    else
      storage_detail::release(ptr_);
    mapping_ = {};
    ptr_ = nullptr;
    size_ = capacity_ = 0;
  }
  void take(Storage& o) {
    ptr_ = o.ptr_;
    size_ = o.size_;
    capacity_ = o.capacity_;
    mapping_ = o.mapping_;
    o.ptr_ = nullptr;
    o.size_ = o.capacity_ = 0;
    o.mapping_ = {};
  }
  // Fresh storage of n values; the old contents are dropped.
  void reallocate(size_t n) {
    free_all();
    if (n) ptr_ = static_cast<T*>(storage_detail::allocate(n * sizeof(T)));
    size_ = n;
    capacity_ = n;
  }
  // Heap storage of at least n values keeping the current ones.
  void grow_to(size_t n) {
    const size_t keep = std::min(size_, n);
    T* fresh = n ? static_cast<T*>(storage_detail::allocate(n * sizeof(T))) : nullptr;
    if (keep) std::memcpy(fresh, ptr_, keep * sizeof(T));
    free_all();
    ptr_ = fresh;
    size_ = keep;
    capacity_ = n;
  }
  void assign_from(const T* src, size_t n) {
    if (n > capacity_ || mapped()) reallocate(n);
    if (n) std::memcpy(ptr_, src, n * sizeof(T));
    size_ = n;
  }

  T* ptr_ = nullptr;
  size_t size_ = 0;
  size_t capacity_ = 0;
  storage_detail::Mapping mapping_;
};

}  // namespace stun
