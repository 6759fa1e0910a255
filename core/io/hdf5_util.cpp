#include "core/io/hdf5_util.h"

#include "core/util/error.h"

namespace stun::hdf5 {

namespace {

// HDF5 closes what is still open when the process exits. A file whose last
// flush failed (a full disk) stays open inside the library, and closing it
// again at exit crashed (issue 18, crash 7): stun closes every file itself,
// so the library's exit handler is turned off before its first use.
[[maybe_unused]] const herr_t g_no_atexit = H5dont_atexit();

}  // namespace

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
  // A failed system call comes as "file write failed: time = ..., filename =
  // ..., errno = 28, error message = 'No space left on device', buf = ...":
  // keep what failed and the system's reason.
  const std::string key = "error message = '";
  const size_t at = out.find(key);
  if (at != std::string::npos) {
    const size_t end = out.find('\'', at + key.size());
    const size_t colon = out.find(':');
    const std::string what = colon == std::string::npos ? std::string() : out.substr(0, colon);
    if (end != std::string::npos)
      out = (what.empty() ? "" : what + ": ") + out.substr(at + key.size(), end - at - key.size());
  }
  return out;
}

std::string with_detail(const std::string& msg) {
  std::string d = detail();
  return d.empty() ? msg : msg + " (" + d + ")";
}

void refuse_outside_references(hid_t file, const std::string& what) {
  struct Visit {
    hid_t file;
    std::string problem;
  } visit{file, {}};
  const herr_t r = H5Lvisit(
      file, H5_INDEX_NAME, H5_ITER_NATIVE,
      [](hid_t group, const char* name, const H5L_info_t* info, void* data) -> herr_t {
        auto* v = static_cast<Visit*>(data);
        if (info->type == H5L_TYPE_EXTERNAL) {
          v->problem = std::string("/") + name + " is an HDF5 external link to another file";
        } else if (info->type != H5L_TYPE_HARD) {
          v->problem = std::string("/") + name + " is a soft or user-defined HDF5 link";
        } else {
          H5O_info_t oi;
          if (H5Oget_info_by_name2(group, name, &oi, H5O_INFO_BASIC, H5P_DEFAULT) < 0) {
            v->problem = std::string("/") + name + " cannot be read (damaged)";
          } else if (oi.type == H5O_TYPE_DATASET) {
            const Hid ds(H5Dopen2(group, name, H5P_DEFAULT), H5Dclose);
            const Hid dcpl(ds ? H5Dget_create_plist(ds.get()) : H5I_INVALID_HID, H5Pclose);
            if (!dcpl) {
              v->problem = std::string("/") + name + " cannot be opened (damaged)";
            } else if (H5Pget_external_count(dcpl.get()) != 0 ||
                       H5Pget_layout(dcpl.get()) == H5D_VIRTUAL) {
              v->problem = std::string("/") + name + " keeps its data in other files";
            }
          }
        }
        return v->problem.empty() ? 0 : 1;
      },
      &visit);
  if (!visit.problem.empty())
    throw StunError(what + ": " + visit.problem + "; stun reads only what is inside the file");
  if (r < 0) throw StunError(with_detail(what + ": cannot list the file's objects (damaged)"));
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
  STUN_CHECK_GE(H5Tset_size(t.get(), H5T_VARIABLE), 0, "H5Tset_size failed");
  STUN_CHECK_GE(H5Tset_cset(t.get(), cset), 0, "H5Tset_cset failed");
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
