#include "core/util/atomic_file.h"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <fstream>
#include <sstream>

#include "core/util/error.h"

namespace stun {
namespace fs = std::filesystem;

namespace {

// Numbers the temporaries of this process: ".NAME.tmp-PID-N".
std::atomic<unsigned> g_temp_counter{0};

// The temporary beside `path` that a writer fills before renaming it;
// throws when the folder does not exist.
fs::path temporary_for(const fs::path& path) {
  const fs::path dir = path.parent_path().empty() ? fs::path(".") : path.parent_path();
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw StunError(path.string() + ": folder '" + dir.string() + "' does not exist");
  return dir / ("." + path.filename().string() + ".tmp-" + std::to_string(::getpid()) + "-" +
                std::to_string(g_temp_counter++));
}

}  // namespace

int remove_stale_temporaries(const fs::path& dir) {
  int removed = 0;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return 0;
  for (auto it = fs::directory_iterator(dir, ec); !ec && it != fs::directory_iterator();
       it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const size_t at = name.rfind(".tmp-");
    if (name.size() < 2 || name[0] != '.' || at == std::string::npos) continue;
    // ".NAME.tmp-PID-N": the PID between "tmp-" and the last '-'.
    const std::string rest = name.substr(at + 5);
    const size_t dash = rest.find('-');
    if (dash == std::string::npos || dash == 0) continue;
    const std::string pid_text = rest.substr(0, dash);
    if (pid_text.find_first_not_of("0123456789") != std::string::npos) continue;
    if (rest.substr(dash + 1).find_first_not_of("0123456789") != std::string::npos) continue;
    const long pid = std::stol(pid_text);
    const bool alive = pid > 0 && (::kill(pid_t(pid), 0) == 0 || errno == EPERM);
    if (alive || !it->is_regular_file(ec)) continue;
    std::error_code rm;
    if (fs::remove(it->path(), rm)) ++removed;
  }
  return removed;
}

PendingFile::PendingFile(const fs::path& path) : target_(path), tmp_(temporary_for(path)) {}

PendingFile::~PendingFile() {
  if (committed_) return;
  std::error_code ec;
  fs::remove(tmp_, ec);
}

void PendingFile::commit() {
  STUN_CHECK(!committed_, "PendingFile: committed twice");
  std::error_code ec;
  fs::rename(tmp_, target_, ec);
  if (ec) throw StunError(target_.string() + ": cannot write: " + ec.message());
  committed_ = true;
}

void write_atomically(const fs::path& path, const std::function<void(const fs::path&)>& write) {
  PendingFile file(path);
  write(file.temporary());
  file.commit();
}

namespace {

// Writes `bytes` to `tmp` and closes it, checking both (a full disk shows
// at the write, the flush or the close).
void write_bytes(const fs::path& target, const fs::path& tmp, const std::string& bytes) {
  std::ofstream out(tmp, std::ios::binary);
  if (!out) throw StunError(target.string() + ": cannot write: " + errno_text(errno));
  out.write(bytes.data(), std::streamsize(bytes.size()));
  out.flush();
  if (!out) throw StunError(target.string() + ": write failed: " + errno_text(errno));
  out.close();
  if (!out) throw StunError(target.string() + ": write failed: " + errno_text(errno));
}

}  // namespace

void write_text_atomically(const fs::path& path, const std::string& text) {
  write_atomically(path, [&](const fs::path& tmp) { write_bytes(path, tmp, text); });
}

void write_files_atomically(const std::vector<std::pair<fs::path, std::string>>& files) {
  std::vector<fs::path> temps;
  std::error_code ec;
  auto remove_all = [&] {
    for (const fs::path& t : temps) fs::remove(t, ec);
  };
  try {
    for (const auto& [path, bytes] : files) {
      temps.push_back(temporary_for(path));
      write_bytes(path, temps.back(), bytes);
    }
  } catch (...) {
    remove_all();
    throw;
  }
  for (size_t i = 0; i < files.size(); ++i) {
    fs::rename(temps[i], files[i].first, ec);
    if (ec) {
      const std::string why = ec.message();
      for (size_t j = i; j < temps.size(); ++j) fs::remove(temps[j], ec);
      throw StunError(files[i].first.string() + ": cannot write: " + why);
    }
  }
}

std::string read_text_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw StunError(path.string() + ": cannot open: " + errno_text(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace stun
