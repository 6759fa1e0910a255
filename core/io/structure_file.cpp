#include "core/io/structure_file.h"

#include <matio.h>

#include <cstdint>
#include <string>
#include <system_error>

#include "core/io/structure_file_internal.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/isolated.h"

// The structure file: the public functions. Its matio plumbing, text, reader
// and writer are in structure_file_matio.cpp, structure_file_text.cpp,
// structure_file_reader.cpp and structure_file_writer.cpp.

namespace stun {
namespace fs = std::filesystem;
using namespace structure_file;

PlaceDataset read_structure_file(const fs::path& path) {
  // libmatio trusts the file's structure (nesting, declared counts) and can
  // crash or allocate without bound on a damaged one: the file is read in a
  // child process first, so that such a crash becomes a message.
  std::error_code ec;
  const uint64_t size = fs::file_size(path, ec);
  IsolationLimits limits;
  limits.extra_memory_bytes = (uint64_t(1) << 30) + (ec ? 0 : 32 * size);
  run_isolated(
      path.string(), "libmatio", [&] { (void)read_structure_file_here(path); }, limits);
  return read_structure_file_here(path);
}

void write_structure_file(const fs::path& path, const PlaceDataset& d, MatVersion version,
                          NameStorage names) {
  const std::string file = path.string();
  validate_dataset(d, file);
  const MatioSession session;
  write_atomically(path, [&](const fs::path& tmp) {
    MatVar db = make_db_struct(d, version, names, file);
    const mat_ft format = version == MatVersion::V73 ? MAT_FT_MAT73 : MAT_FT_MAT5;
    // A fixed header text instead of matio's default "Created on: <date>",
    // so the same dataset always gives the same bytes.
    const char* header = version == MatVersion::V73
                             ? "MATLAB 7.3 MAT-file, Platform: GLNXA64, Created by: STUN Studio"
                             : "MATLAB 5.0 MAT-file, Platform: GLNXA64, Created by: STUN Studio";
    MatFile mat(Mat_CreateVer(tmp.c_str(), header, format));
    if (!mat) throw StunError(file + ": cannot create the file" + matio_reason());
    if (Mat_VarWrite(mat.get(), db.get(), MAT_COMPRESSION_ZLIB) != 0) {
      throw StunError(file + ": cannot write " + kStructName + matio_reason());
    }
    if (Mat_Close(mat.release()) != 0) {
      throw StunError(file + ": cannot finish writing" + matio_reason());
    }
  });
}

}  // namespace stun
