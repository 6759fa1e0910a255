// The run file's reader (run_file_reader_internal.h): opening the file, its
// format and version, the order in which its groups are read, and the public
// read functions.

#include <optional>
#include <string>
#include <system_error>

#include "core/io/run_file_reader_internal.h"
#include "core/util/error.h"

namespace stun::run_file {
namespace fs = std::filesystem;
using namespace hdf5;

RunReader::RunReader(const fs::path& path, const RunReadOptions& opt)
    : file_(path.string()), opt_(opt) {
  std::error_code ec;
  if (!fs::exists(path, ec))
    fail("cannot open: " + std::make_error_code(std::errc::no_such_file_or_directory).message());
  if (fs::is_directory(path, ec)) fail("is a folder, not a run file");
  if (H5Fis_hdf5(path.c_str()) <= 0) fail("not an HDF5 file (or damaged)");
  id_ = Hid(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!id_) fail(with_detail("not an HDF5 file (or damaged)"));
}

void RunReader::check_format() {
  const hid_t root = id_.get();
  htri_t has = H5Aexists(root, "format");
  if (has < 0) fail(with_detail("cannot read the attributes of /"));
  if (has == 0) {
    // RunFileStream writes "format" last: a file with the rest of the
    // root's attributes is a run whose writer stopped (killed) before it
    // was finished.
    if (H5Aexists(root, "version") > 0 && H5Aexists(root, "tool") > 0)
      fail(
          "an unfinished run file: its writer stopped before the end (attribute 'format', "
          "written last, is missing)");
    fail("not a STUN run file (attribute 'format' is missing)");
  }
  std::optional<std::string> format;
  try {
    format = text_attr(root, "format", "/");
  } catch (const StunError&) {
    fail("not a STUN run file (attribute 'format' is not a string)");
  }
  if (*format != kFormat) {
    fail("not a STUN run file (attribute 'format' is '" + *format + "', expected '" + kFormat +
         "')");
  }
}

RunFile RunReader::read() {
  check_format();
  refuse_outside_references(id_.get(), file_);
  RunFile run;
  const hid_t root = id_.get();
  std::optional<int64_t> version = int_attr(root, "version", "/");
  if (!version) fail("attribute 'version' is missing");
  if (*version > kVersion) {
    fail("run file version " + std::to_string(*version) +
         " is newer than this build of STUN Studio supports (version " + std::to_string(kVersion) +
         ")");
  }
  if (*version < 1) fail("attribute 'version' is " + std::to_string(*version) + ", expected 1");
  run.created = text_attr(root, "created", "/").value_or("");
  run.tool = text_attr(root, "tool", "/").value_or("");
  read_dataset(run);
  read_methods(run);
  read_training(run);
  read_verification(run);
  validate_run(run, file_);
  return run;
}

void RunReader::fail(const std::string& msg) const { throw StunError(file_ + ": " + msg); }

RunFile read_run(const fs::path& path, const RunReadOptions& opt) {
  RunReader reader(path, opt);
  return reader.read();
}

void check_run_format(const fs::path& path) {
  RunReader reader(path, {});
  reader.check_format();
}

}  // namespace stun::run_file
