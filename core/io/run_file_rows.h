#pragma once
// A stored method's arrays read from a run file a block of rows at a time
// (HDF5 hyperslabs), so a run of any size can be copied without holding its
// descriptors: adding methods to a run (add_methods_to_run_file) streams the
// file's own methods into the new file this way.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include "core/util/matrix.h"

namespace stun {

class RunFileRows {
 public:
  // Opens `path` read-only. Throws StunError naming the file when it is not
  // an HDF5 file; read_run_file() is what checks that it is a valid run.
  explicit RunFileRows(const std::filesystem::path& path);
  ~RunFileRows();
  RunFileRows(const RunFileRows&) = delete;
  RunFileRows& operator=(const RunFileRows&) = delete;

  // Whether /methods/METHOD stores ARRAY (db_mu, q_mu, db_sigma_sq, q_sigma_sq).
  bool has(const std::string& method, const std::string& array) const;
  // Rows [first, first + rows) of /methods/METHOD/ARRAY, a 2-D float32
  // array, as float32 (rows x its columns). Throws StunError naming the file
  // and the array when it is missing, not 2-D float, the rows are outside
  // it, or the read fails (a damaged file).
  MatrixF read(const std::string& method, const std::string& array, int64_t first,
               int64_t rows) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stun
