#pragma once
// The structure file's parts (internal to core/io): dbStruct's name and
// fields, the matio plumbing that the reader and the writer share
// (structure_file_matio.cpp), MATLAB text to and from UTF-8
// (structure_file_text.cpp), the reader (structure_file_reader.cpp) and the
// writer (structure_file_writer.cpp). Both formats, v5 and v7.3 (HDF5), are
// read and written through libmatio. structure_file.cpp holds the public
// functions.

#include <matio.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "core/io/hdf5_util.h"
#include "core/io/place_dataset.h"
#include "core/io/structure_file.h"

namespace stun::structure_file {

inline constexpr const char* kStructName = "dbStruct";
inline constexpr const char* kFields[] = {
    "whichSet",  "dbImageFns", "utmDb",      "qImageFns",    "utmQ",
    "numImages", "numQueries", "posDistThr", "posDistSqThr", "nonTrivPosDistSqThr"};
inline constexpr unsigned kNumFields = sizeof(kFields) / sizeof(kFields[0]);

// ---------------------------------------------------------------------------
// matio plumbing (structure_file_matio.cpp): RAII handles, logging, and one
// lock because matio's log handler and serial HDF5 are process-global.

struct MatCloser {
  void operator()(mat_t* mat) const { Mat_Close(mat); }
};
struct VarFreer {
  void operator()(matvar_t* var) const { Mat_VarFree(var); }
};
using MatFile = std::unique_ptr<mat_t, MatCloser>;
using MatVar = std::unique_ptr<matvar_t, VarFreer>;

// Scope of one read or write: holds the lock, routes matio's messages to
// capture_matio_log instead of stderr (its default handler aborts on some
// errors), and silences HDF5's error printing, putting it back afterwards so
// other HDF5 users see no change.
class MatioSession {
 public:
  MatioSession();
  MatioSession(const MatioSession&) = delete;
  MatioSession& operator=(const MatioSession&) = delete;

 private:
  static std::mutex& mutex();
  std::lock_guard<std::mutex> lock_;
  hdf5::QuietHdf5 quiet_;
};

// " (matio: ...)" when matio said why, else "".
std::string matio_reason();

// "3x4" (the variable's dimensions), "0x0" without any.
std::string dims_string(const matvar_t* v);
// "double", "cell", "char", ...
const char* class_name(const matvar_t* v);
// "3x4 double".
std::string describe(const matvar_t* v);
// Elements of the variable (0 without dimensions), SIZE_MAX when their
// count overflows.
size_t numel(const matvar_t* v);
bool is_vector(const matvar_t* v);

// ---------------------------------------------------------------------------
// Text (structure_file_text.cpp): MATLAB chars are UTF-16 code units (v7.3,
// and v5 as miUINT16/miUTF16) or bytes (v5 miUTF8/miUINT8); the project keeps
// UTF-8 strings.

void append_utf8(std::string& out, uint32_t cp);
std::string utf16_to_utf8(const std::vector<uint16_t>& units);
// Invalid UTF-8 sequences become U+FFFD.
std::vector<uint16_t> utf8_to_utf16(const std::string& text);

// ---------------------------------------------------------------------------
// Reading (structure_file_reader.cpp) and writing (structure_file_writer.cpp).

// Reads the structure file at `path` in this process.
PlaceDataset read_structure_file_here(const std::filesystem::path& path);
// Builds dbStruct with the ten fields in NetVLAD's order; `file` prefixes
// every message.
MatVar make_db_struct(const PlaceDataset& d, MatVersion version, NameStorage storage,
                      const std::string& file);

}  // namespace stun::structure_file
