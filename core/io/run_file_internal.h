#pragma once
// The run file's parts (internal to core/io; docs/formats.md "Run file"): its
// constants, the in-memory checks the writer and the reader share
// (run_file_checks.cpp), the writer (run_file_writer.cpp) and the reader
// (run_file_reader_internal.h). run_file.cpp holds the public functions.

#include <hdf5.h>

#include <filesystem>
#include <string>

#include "core/io/hdf5_util.h"
#include "core/io/run_file.h"

namespace stun::run_file {

inline constexpr char kFormat[] = "stun-run";
inline constexpr int64_t kVersion = 1;
inline const char* const kKinds[] = {"stun",    "teacher", "mc_dropout", "pfe",
                                     "pfe_mls", "btl",     "external"};
// Arrays whose element count exceeds this are treated as damage, not data.
inline constexpr hsize_t kMaxElements = hsize_t(1) << 40;

std::string method_path(const MethodRecord& m);
// Not empty, not "." and without '/': an HDF5 link name of its own.
bool valid_link_name(const std::string& s);
bool valid_utf8(const std::string& s);
// Throws StunError naming `what` for a dataset, positives, method or
// training curves that a run file cannot hold.
void check_dataset(const RunFile& run, const std::string& what);
void check_positives(const Positives& p, int64_t nq, int64_t ndb, const std::string& what);
void check_method(const MethodRecord& m, int64_t nq, int64_t ndb, const std::string& what);
void check_training(const TrainingCurves& t, const std::string& what);
// A verification of method `m` (its record, K its retrieval depth): Nq x k
// with 1 <= k <= K, counts >= -1, the texts UTF-8.
void check_verification(const VerificationRecord& v, const MethodRecord* m, int64_t k, int64_t nq,
                        const std::string& what);
// Rows first_row.. of a descriptor (or, with `variance`, a variance) array,
// written block by block: finite, and variances not negative. Messages name
// where[row][column] with the row in the whole array.
void check_rows(const MatrixF& m, int64_t first_row, bool variance, const std::string& what,
                const std::string& where);
// m's name, kind, attributes, dim and sigma_dim, without descriptors,
// variances or retrieval (a derived method's base and q_u are kept).
MethodRecord without_arrays(const MethodRecord& m);
// Every text the writer stores is UTF-8 without NUL (h5py decodes it as str).
void check_all_text(const RunFile& run, const std::string& what);
// Whether a record holds only shapes (read with load_descriptors = false).
bool descriptors_absent(const MethodRecord& m);

// Reads the run file at `path`.
RunFile read_run(const std::filesystem::path& path, const RunReadOptions& opt);
// Throws StunError unless `path` is an HDF5 file whose root says "stun-run".
void check_run_format(const std::filesystem::path& path);

}  // namespace stun::run_file
