#pragma once
// The run file's reader (internal to core/io; run_file_internal.h): RunReader,
// in three parts. run_file_reader.cpp opens the file, checks its format and
// version and holds the public read functions; run_file_reader_hdf5.cpp opens
// groups, datasets and attributes, each checked, and reads them;
// run_file_reader_groups.cpp reads /dataset, /methods and /training.

#include <hdf5.h>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/io/hdf5_util.h"
#include "core/io/run_file.h"
#include "core/io/run_file_internal.h"

namespace stun::run_file {

// An open dataset with its path (for messages) and shape.
struct Array {
  hdf5::Hid id;
  std::string path;
  std::vector<hsize_t> dims;

  hsize_t dim(size_t i) const { return dims[i]; }
};

// Reads one run file; every message it throws starts with the file's path.
class RunReader {
 public:
  // Throws unless `path` is an HDF5 file it can open.
  RunReader(const std::filesystem::path& path, const RunReadOptions& opt);

  // Throws unless the root attribute format is "stun-run".
  void check_format();
  // The format, the version, the root's attributes, /dataset, /methods,
  // /training and /verification, then validate_run.
  RunFile read();

 private:
  [[noreturn]] void fail(const std::string& msg) const;

  // Groups, datasets and attributes (run_file_reader_hdf5.cpp).

  static std::string attr_label(const char* name, const std::string& obj_path);
  bool has_link(hid_t parent, const std::string& name, const std::string& path) const;
  // Opens a child object of the expected type; "<path> is missing" if absent.
  hdf5::Hid open(hid_t parent, const std::string& name, const std::string& path,
                 H5I_type_t type) const;
  hdf5::Hid open_group(hid_t parent, const std::string& name, const std::string& path) const;
  // Opens a dataset, checks its type class, reads its shape.
  Array open_array(hid_t parent, const std::string& parent_path, const std::string& name,
                   H5T_class_t cls) const;
  // Throws "<path> has shape AxB, expected <text>" unless the shape matches;
  // -1 in `want` matches any extent.
  void expect_shape(const Array& a, const std::vector<int64_t>& want,
                    const std::string& text) const;
  void read_raw(const Array& a, hid_t mem_type, void* out, size_t count) const;
  MatrixF read_f32(const Array& a) const;
  MatrixD read_f64(const Array& a) const;
  MatrixI64 read_i64(const Array& a) const;
  std::vector<int64_t> read_i64_vector(const Array& a) const;
  std::vector<double> read_f64_vector(const Array& a) const;
  // A 1-D string dataset, variable- or fixed-length (h5py writes either).
  std::vector<std::string> read_strings(const Array& a) const;
  // An attribute of exactly one value, or nullopt when absent.
  std::optional<hdf5::Hid> open_attr(hid_t obj, const char* name,
                                     const std::string& obj_path) const;
  H5T_class_t attr_class(const hdf5::Hid& a, const char* name, const std::string& obj_path) const;
  std::optional<std::string> text_attr(hid_t obj, const char* name,
                                       const std::string& obj_path) const;
  std::optional<int64_t> int_attr(hid_t obj, const char* name, const std::string& obj_path) const;
  std::optional<double> number_attr(hid_t obj, const char* name, const std::string& obj_path) const;
  double required_number(hid_t obj, const char* name, const std::string& obj_path) const;
  // Names of a group's members: creation order when the writer tracked it
  // (this one does), otherwise alphabetical.
  std::vector<std::string> member_names(hid_t group, const std::string& path) const;
  // Members of `group` that are groups, sorted by their `order` attribute
  // (members without one come last, in listing order).
  std::vector<std::pair<std::string, hdf5::Hid>> ordered_groups(hid_t group,
                                                                const std::string& path) const;

  // The run's groups (run_file_reader_groups.cpp).

  // An image root as stored; when that folder is not there, the same root
  // relative to the run file's folder (a run moved with its dataset, or a
  // root written relative by an older version).
  std::string image_root(hid_t gid, const char* name, const std::string& gp) const;
  void read_dataset(RunFile& run) const;
  // Optional (runs written before 0.2 have none): one 1-D float or string
  // dataset per attribute, with one value per image.
  std::vector<Attribute> read_attributes(hid_t parent, const std::string& parent_path,
                                         const std::string& name, int64_t count) const;
  void read_methods(RunFile& run) const;
  void read_training(RunFile& run) const;
  // Optional: /verification/<method>/inliers with its settings.
  void read_verification(RunFile& run) const;

  std::string file_;
  RunReadOptions opt_;
  hdf5::Hid id_;
};

}  // namespace stun::run_file
