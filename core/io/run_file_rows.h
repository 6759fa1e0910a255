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
#include "core/util/progress.h"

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

class RunFileStream;
struct RunFile;
struct VerificationRecord;

// The stored methods of `base` (the run file `from` read without its
// descriptors) into `stream`, in order: each method's queries, then its
// database, a block of rows at a time (`block_rows` rows, or 0 for blocks
// of about 64 MB), then its retrieval. The verification and training
// curves are the caller's to pass on. Throws StunError naming the file;
// Cancelled when ctx.stop says so.
void copy_stored_methods(RunFileStream& stream, const RunFile& base,
                         const std::filesystem::path& from, int64_t block_rows,
                         const JobContext& ctx);

// Stores `v` in the run file `path`, replacing an earlier verification of
// the same method: the run is copied (as above) into a temporary that
// replaces the file only when complete, so a failure or a stop leaves the
// file as it was. Throws StunError naming the file and what does not fit
// (no such method, a shape other than Nq x k with k at most its K).
void store_verification(const std::filesystem::path& path, const VerificationRecord& v,
                        const JobContext& ctx = {});

}  // namespace stun
