#pragma once
// HDF5 plumbing shared by the run file and the structure file readers
// (internal to core/io): identifiers closed on unwinding, HDF5's own error
// printing silenced while we read, its innermost error text for our
// messages, and the string and shape helpers both need.

#include <hdf5.h>

#include <string>
#include <vector>

namespace stun::hdf5 {

// Owns one HDF5 identifier and closes it with the matching H5*close, so no
// handle leaks when an exception unwinds.
class Hid {
 public:
  using Closer = herr_t (*)(hid_t);

  Hid() = default;
  Hid(hid_t id, Closer closer) : id_(id), closer_(closer) {}
  Hid(const Hid&) = delete;
  Hid& operator=(const Hid&) = delete;
  Hid(Hid&& o) noexcept : id_(o.id_), closer_(o.closer_) { o.id_ = H5I_INVALID_HID; }
  Hid& operator=(Hid&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = o.id_;
      closer_ = o.closer_;
      o.id_ = H5I_INVALID_HID;
    }
    return *this;
  }
  ~Hid() { reset(); }

  hid_t get() const { return id_; }
  explicit operator bool() const { return id_ >= 0; }

  // Closes now and reports whether HDF5 succeeded (the file's final flush).
  bool close() {
    herr_t r = 0;
    if (id_ >= 0 && closer_) r = closer_(id_);
    id_ = H5I_INVALID_HID;
    return r >= 0;
  }

 private:
  void reset() {
    if (id_ >= 0 && closer_) closer_(id_);
    id_ = H5I_INVALID_HID;
  }

  hid_t id_ = H5I_INVALID_HID;
  Closer closer_ = nullptr;
};

// Turns off HDF5's printing of its error stack for the current thread while
// alive, so a damaged file produces our message only; restores it after.
class QuietHdf5 {
 public:
  QuietHdf5() {
    H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietHdf5() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }
  QuietHdf5(const QuietHdf5&) = delete;
  QuietHdf5& operator=(const QuietHdf5&) = delete;

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
};

// The innermost description on HDF5's error stack (what actually went
// wrong), then clears the stack.
std::string detail();
// `msg`, with " (<detail()>)" when HDF5 said why.
std::string with_detail(const std::string& msg);
// "3x4", or "scalar" without dimensions.
std::string shape_text(const std::vector<hsize_t>& dims);
// "integer", "float", "string", ...
std::string class_text(H5T_class_t c);
// Variable-length string type in the given character set.
Hid vlen_string_type(H5T_cset_t cset);
// Frees what HDF5 allocated for variable-length data read into `buf`.
herr_t reclaim_vlen(hid_t type, hid_t space, void* buf);
// Throws StunError(what + ...) when the file reaches outside itself: an
// external, soft or user-defined link anywhere below the root, or a dataset
// with external storage or a virtual layout (data in other files). Only hard
// links are followed, so nothing outside the file is opened on the way.
void refuse_outside_references(hid_t file, const std::string& what);
// Bytes of a fixed-length HDF5 string up to its padding.
std::string fixed_string(const char* p, size_t size, H5T_str_t pad);

}  // namespace stun::hdf5
