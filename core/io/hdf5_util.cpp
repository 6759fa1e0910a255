#include "core/io/hdf5_util.h"

#include "core/util/error.h"

namespace stun::hdf5 {

// The innermost description on HDF5's error stack (what actually went
// wrong), then clears the stack.
std::string detail() {
  std::string out;
  H5Ewalk2(
      H5E_DEFAULT, H5E_WALK_UPWARD,
      [](unsigned, const H5E_error2_t* e, void* data) -> herr_t {
        auto* s = static_cast<std::string*>(data);
        if (s->empty() && e && e->desc && *e->desc) *s = e->desc;
        return 0;
      },
      &out);
  H5Eclear2(H5E_DEFAULT);
  return out;
}

std::string with_detail(const std::string& msg) {
  std::string d = detail();
  return d.empty() ? msg : msg + " (" + d + ")";
}

std::string shape_text(const std::vector<hsize_t>& dims) {
  if (dims.empty()) return "scalar";
  std::string s;
  for (size_t i = 0; i < dims.size(); ++i) {
    if (i) s += "x";
    s += std::to_string(dims[i]);
  }
  return s;
}

std::string class_text(H5T_class_t c) {
  switch (c) {
    case H5T_INTEGER:
      return "integer";
    case H5T_FLOAT:
      return "float";
    case H5T_STRING:
      return "string";
    case H5T_COMPOUND:
      return "compound";
    case H5T_ENUM:
      return "enum";
    case H5T_ARRAY:
      return "array";
    case H5T_VLEN:
      return "vlen";
    default:
      return "unsupported";
  }
}

// Variable-length string type in the given character set.
Hid vlen_string_type(H5T_cset_t cset) {
  Hid t(H5Tcopy(H5T_C_S1), H5Tclose);
  STUN_CHECK(bool(t), "H5Tcopy failed");
  STUN_CHECK(H5Tset_size(t.get(), H5T_VARIABLE) >= 0, "H5Tset_size failed");
  STUN_CHECK(H5Tset_cset(t.get(), cset) >= 0, "H5Tset_cset failed");
  return t;
}

herr_t reclaim_vlen(hid_t type, hid_t space, void* buf) {
#if H5_VERSION_GE(1, 12, 0)
  return H5Treclaim(type, space, H5P_DEFAULT, buf);
#else
  return H5Dvlen_reclaim(type, space, H5P_DEFAULT, buf);
#endif
}

// Bytes of a fixed-length HDF5 string up to its padding.
std::string fixed_string(const char* p, size_t size, H5T_str_t pad) {
  size_t n = 0;
  while (n < size && p[n] != '\0') ++n;
  if (pad == H5T_STR_SPACEPAD) {
    while (n > 0 && p[n - 1] == ' ') --n;
  }
  return std::string(p, n);
}

}  // namespace stun::hdf5
