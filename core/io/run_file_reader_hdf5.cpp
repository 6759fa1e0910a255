// The run file reader's HDF5 access (run_file_reader_internal.h): groups,
// datasets and attributes opened with their type and shape checked, arrays,
// strings and single-value attributes read, and a group's members listed.

#include <algorithm>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/io/run_file_reader_internal.h"

namespace stun::run_file {
using namespace hdf5;

std::string RunReader::attr_label(const char* name, const std::string& obj_path) {
  return "attribute '" + std::string(name) + "'" + (obj_path == "/" ? "" : " of " + obj_path);
}

bool RunReader::has_link(hid_t parent, const std::string& name, const std::string& path) const {
  htri_t e = H5Lexists(parent, name.c_str(), H5P_DEFAULT);
  if (e < 0) fail(with_detail("cannot read " + path));
  return e > 0;
}

Hid RunReader::open(hid_t parent, const std::string& name, const std::string& path,
                    H5I_type_t type) const {
  if (!has_link(parent, name, path)) fail(path + " is missing");
  Hid obj(H5Oopen(parent, name.c_str(), H5P_DEFAULT), H5Oclose);
  if (!obj) fail(with_detail("cannot open " + path));
  if (H5Iget_type(obj.get()) != type) {
    fail(path + " is not a " + std::string(type == H5I_GROUP ? "group" : "dataset"));
  }
  return obj;
}

Hid RunReader::open_group(hid_t parent, const std::string& name, const std::string& path) const {
  return open(parent, name, path, H5I_GROUP);
}

Array RunReader::open_array(hid_t parent, const std::string& parent_path, const std::string& name,
                            H5T_class_t cls) const {
  Array a;
  a.path = parent_path + "/" + name;
  a.id = open(parent, name, a.path, H5I_DATASET);
  Hid type(H5Dget_type(a.id.get()), H5Tclose);
  if (!type) fail(with_detail("cannot read the type of " + a.path));
  H5T_class_t have = H5Tget_class(type.get());
  if (have != cls) {
    fail(a.path + " has type " + class_text(have) + ", expected " + class_text(cls));
  }
  Hid space(H5Dget_space(a.id.get()), H5Sclose);
  int rank = space ? H5Sget_simple_extent_ndims(space.get()) : -1;
  if (rank < 0) fail(with_detail("cannot read the shape of " + a.path));
  a.dims.resize(size_t(rank));
  if (rank > 0 && H5Sget_simple_extent_dims(space.get(), a.dims.data(), nullptr) < 0) {
    fail(with_detail("cannot read the shape of " + a.path));
  }
  hsize_t n = 1;
  for (hsize_t d : a.dims) {
    if (d != 0 && n > kMaxElements / d) fail(a.path + " has an impossible shape (damaged file)");
    n *= d;
  }
  return a;
}

void RunReader::expect_shape(const Array& a, const std::vector<int64_t>& want,
                             const std::string& text) const {
  bool ok = a.dims.size() == want.size();
  for (size_t i = 0; ok && i < want.size(); ++i) {
    ok = want[i] < 0 || int64_t(a.dims[i]) == want[i];
  }
  if (!ok) fail(a.path + " has shape " + shape_text(a.dims) + ", expected " + text);
}

void RunReader::read_raw(const Array& a, hid_t mem_type, void* out, size_t count) const {
  if (count == 0) return;
  if (H5Dread(a.id.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out) < 0) {
    fail(with_detail("cannot read " + a.path));
  }
}

MatrixF RunReader::read_f32(const Array& a) const {
  MatrixF m(int64_t(a.dim(0)), int64_t(a.dim(1)));
  read_raw(a, H5T_NATIVE_FLOAT, m.data.data(), m.data.size());
  return m;
}

MatrixD RunReader::read_f64(const Array& a) const {
  MatrixD m(int64_t(a.dim(0)), int64_t(a.dim(1)));
  read_raw(a, H5T_NATIVE_DOUBLE, m.data.data(), m.data.size());
  return m;
}

MatrixI64 RunReader::read_i64(const Array& a) const {
  MatrixI64 m(int64_t(a.dim(0)), int64_t(a.dim(1)));
  read_raw(a, H5T_NATIVE_INT64, m.data.data(), m.data.size());
  return m;
}

std::vector<int64_t> RunReader::read_i64_vector(const Array& a) const {
  std::vector<int64_t> v(size_t(a.dim(0)));
  read_raw(a, H5T_NATIVE_INT64, v.data(), v.size());
  return v;
}

std::vector<double> RunReader::read_f64_vector(const Array& a) const {
  std::vector<double> v(size_t(a.dim(0)));
  read_raw(a, H5T_NATIVE_DOUBLE, v.data(), v.size());
  return v;
}

std::vector<std::string> RunReader::read_strings(const Array& a) const {
  const size_t n = size_t(a.dim(0));
  std::vector<std::string> out;
  if (n == 0) return out;
  Hid ftype(H5Dget_type(a.id.get()), H5Tclose);
  Hid space(H5Dget_space(a.id.get()), H5Sclose);
  if (!ftype || !space) fail(with_detail("cannot read " + a.path));
  const htri_t vlen = H5Tis_variable_str(ftype.get());
  const H5T_cset_t cset = H5Tget_cset(ftype.get());
  if (vlen < 0 || cset < 0) fail(with_detail("cannot read the type of " + a.path));
  out.reserve(n);
  if (vlen) {
    Hid mtype = vlen_string_type(cset);
    std::vector<char*> ptrs(n, nullptr);
    struct Reclaim {
      hid_t type, space;
      std::vector<char*>* ptrs;
      ~Reclaim() { reclaim_vlen(type, space, ptrs->data()); }
    };
    herr_t r = H5Dread(a.id.get(), mtype.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, ptrs.data());
    Reclaim reclaim{mtype.get(), space.get(), &ptrs};
    if (r < 0) fail(with_detail("cannot read " + a.path));
    for (char* p : ptrs) out.emplace_back(p ? p : "");
  } else {
    const size_t size = H5Tget_size(ftype.get());
    const H5T_str_t pad = H5Tget_strpad(ftype.get());
    if (size == 0) fail("cannot read the type of " + a.path);
    Hid mtype(H5Tcopy(ftype.get()), H5Tclose);
    std::vector<char> buf(n * size);
    read_raw(a, mtype.get(), buf.data(), n);
    for (size_t i = 0; i < n; ++i) out.push_back(fixed_string(buf.data() + i * size, size, pad));
  }
  return out;
}

std::optional<Hid> RunReader::open_attr(hid_t obj, const char* name,
                                        const std::string& obj_path) const {
  htri_t e = H5Aexists(obj, name);
  if (e < 0) fail(with_detail("cannot read " + attr_label(name, obj_path)));
  if (e == 0) return std::nullopt;
  Hid a(H5Aopen(obj, name, H5P_DEFAULT), H5Aclose);
  if (!a) fail(with_detail("cannot read " + attr_label(name, obj_path)));
  Hid space(H5Aget_space(a.get()), H5Sclose);
  hssize_t n = space ? H5Sget_simple_extent_npoints(space.get()) : -1;
  if (n != 1) {
    fail(attr_label(name, obj_path) + " holds " + std::to_string(n) + " values, expected 1");
  }
  return a;
}

H5T_class_t RunReader::attr_class(const Hid& a, const char* name,
                                  const std::string& obj_path) const {
  Hid type(H5Aget_type(a.get()), H5Tclose);
  if (!type) fail(with_detail("cannot read " + attr_label(name, obj_path)));
  return H5Tget_class(type.get());
}

std::optional<std::string> RunReader::text_attr(hid_t obj, const char* name,
                                                const std::string& obj_path) const {
  std::optional<Hid> a = open_attr(obj, name, obj_path);
  if (!a) return std::nullopt;
  const std::string label = attr_label(name, obj_path);
  Hid ftype(H5Aget_type(a->get()), H5Tclose);
  if (!ftype) fail(with_detail("cannot read " + label));
  if (H5Tget_class(ftype.get()) != H5T_STRING) fail(label + " is not a string");
  const htri_t vlen = H5Tis_variable_str(ftype.get());
  const H5T_cset_t cset = H5Tget_cset(ftype.get());
  if (vlen < 0 || cset < 0) fail(with_detail("cannot read " + label));
  if (vlen) {
    Hid mtype = vlen_string_type(cset);
    char* p = nullptr;
    if (H5Aread(a->get(), mtype.get(), &p) < 0) fail(with_detail("cannot read " + label));
    std::string s = p ? p : "";
    H5free_memory(p);
    return s;
  }
  const size_t size = H5Tget_size(ftype.get());
  if (size == 0) fail("cannot read " + label);
  Hid mtype(H5Tcopy(ftype.get()), H5Tclose);
  std::vector<char> buf(size);
  if (H5Aread(a->get(), mtype.get(), buf.data()) < 0) fail(with_detail("cannot read " + label));
  return fixed_string(buf.data(), size, H5Tget_strpad(ftype.get()));
}

std::optional<int64_t> RunReader::int_attr(hid_t obj, const char* name,
                                           const std::string& obj_path) const {
  std::optional<Hid> a = open_attr(obj, name, obj_path);
  if (!a) return std::nullopt;
  if (attr_class(*a, name, obj_path) != H5T_INTEGER) {
    fail(attr_label(name, obj_path) + " is not an integer");
  }
  int64_t v = 0;
  if (H5Aread(a->get(), H5T_NATIVE_INT64, &v) < 0) {
    fail(with_detail("cannot read " + attr_label(name, obj_path)));
  }
  return v;
}

std::optional<double> RunReader::number_attr(hid_t obj, const char* name,
                                             const std::string& obj_path) const {
  std::optional<Hid> a = open_attr(obj, name, obj_path);
  if (!a) return std::nullopt;
  H5T_class_t c = attr_class(*a, name, obj_path);
  if (c != H5T_FLOAT && c != H5T_INTEGER) fail(attr_label(name, obj_path) + " is not a number");
  double v = 0;
  if (H5Aread(a->get(), H5T_NATIVE_DOUBLE, &v) < 0) {
    fail(with_detail("cannot read " + attr_label(name, obj_path)));
  }
  return v;
}

double RunReader::required_number(hid_t obj, const char* name, const std::string& obj_path) const {
  std::optional<double> v = number_attr(obj, name, obj_path);
  if (!v) fail(attr_label(name, obj_path) + " is missing");
  return *v;
}

std::vector<std::string> RunReader::member_names(hid_t group, const std::string& path) const {
  H5G_info_t info;
  if (H5Gget_info(group, &info) < 0) fail(with_detail("cannot read " + path));
  for (H5_index_t index : {H5_INDEX_CRT_ORDER, H5_INDEX_NAME}) {
    std::vector<std::string> names;
    bool ok = true;
    for (hsize_t i = 0; ok && i < info.nlinks; ++i) {
      ssize_t len = H5Lget_name_by_idx(group, ".", index, H5_ITER_INC, i, nullptr, 0, H5P_DEFAULT);
      if (len < 0) {
        ok = false;
        break;
      }
      std::string name(size_t(len) + 1, '\0');
      if (H5Lget_name_by_idx(group, ".", index, H5_ITER_INC, i, name.data(), name.size(),
                             H5P_DEFAULT) < 0) {
        ok = false;
        break;
      }
      name.resize(size_t(len));
      names.push_back(std::move(name));
    }
    if (ok) return names;
  }
  fail(with_detail("cannot list the members of " + path));
}

std::vector<std::pair<std::string, Hid>> RunReader::ordered_groups(hid_t group,
                                                                   const std::string& path) const {
  struct Entry {
    int64_t order;
    std::string name;
    Hid id;
  };
  std::vector<Entry> entries;
  for (std::string& name : member_names(group, path)) {
    Hid g = open_group(group, name, path + "/" + name);
    int64_t order =
        int_attr(g.get(), "order", path + "/" + name).value_or(std::numeric_limits<int64_t>::max());
    entries.push_back({order, std::move(name), std::move(g)});
  }
  std::stable_sort(entries.begin(), entries.end(),
                   [](const Entry& a, const Entry& b) { return a.order < b.order; });
  std::vector<std::pair<std::string, Hid>> out;
  out.reserve(entries.size());
  for (Entry& e : entries) out.emplace_back(std::move(e.name), std::move(e.id));
  return out;
}

}  // namespace stun::run_file
