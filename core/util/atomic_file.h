#pragma once
// Files are written atomically: to a temporary file in the target's folder,
// then renamed over the target, so a crash or Ctrl-C never leaves a truncated
// result behind.

#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace stun {

// A file being written in place of `path`: a temporary beside it
// (".NAME.tmp-PID-N", which remove_stale_temporaries() recognises) that
// commit() renames over `path`. Destroyed without commit(), it removes the
// temporary, so an exception or a cancelled job leaves `path` as it was.
// For writers that fill a file piece by piece (RunFileStream).
class PendingFile {
 public:
  // Throws StunError when the folder does not exist.
  explicit PendingFile(const std::filesystem::path& path);
  ~PendingFile();
  PendingFile(const PendingFile&) = delete;
  PendingFile& operator=(const PendingFile&) = delete;

  const std::filesystem::path& target() const { return target_; }
  const std::filesystem::path& temporary() const { return tmp_; }
  // Renames the temporary over the target; throws StunError naming the
  // target when it cannot (the temporary is then removed).
  void commit();
  bool committed() const { return committed_; }

 private:
  std::filesystem::path target_, tmp_;
  bool committed_ = false;
};

// Calls write(tmp_path) and renames tmp_path to `path` when it returns. On an
// exception the temporary is removed and the exception propagates; `path` is
// untouched. Throws StunError when the folder is not writable.
void write_atomically(const std::filesystem::path& path,
                      const std::function<void(const std::filesystem::path& tmp)>& write);

// Removes the temporaries write_atomically() left in `dir` (not below it)
// when its process was killed: files named ".NAME.tmp-PID-N" whose process
// PID no longer runs (a live writer's are kept). Returns how many went.
int remove_stale_temporaries(const std::filesystem::path& dir);

// Writes several files as one step: every temporary is written in full and
// checked (a full disk fails here, before anything is replaced), then each
// is renamed over its target in the order given. On any failure every
// temporary is removed and no target has changed.
void write_files_atomically(
    const std::vector<std::pair<std::filesystem::path, std::string>>& files);

// Writes `text` to `path` atomically.
void write_text_atomically(const std::filesystem::path& path, const std::string& text);

// Reads a whole file; throws StunError naming the file when it cannot.
std::string read_text_file(const std::filesystem::path& path);

}  // namespace stun
