#include "core/util/memory.h"

#include <sys/resource.h>

#include <fstream>
#include <string>

namespace stun {
namespace {

// A "Name:   1234 kB" line of /proc/self/status, in bytes; -1 when absent.
int64_t status_kb(const char* name) {
  std::ifstream in("/proc/self/status");
  std::string key;
  const std::string want = std::string(name) + ":";
  while (in >> key) {
    if (key == want) {
      int64_t kb = 0;
      in >> kb;
      return kb * 1024;
    }
    std::getline(in, key);
  }
  return -1;
}

}  // namespace

int64_t current_rss_bytes() {
  const int64_t v = status_kb("VmRSS");
  return v < 0 ? 0 : v;
}

int64_t peak_rss_bytes() {
  const int64_t v = status_kb("VmHWM");
  if (v >= 0) return v;
  struct rusage ru {};
  getrusage(RUSAGE_SELF, &ru);
  return int64_t(ru.ru_maxrss) * 1024;
}

bool reset_peak_rss() {
  std::ofstream out("/proc/self/clear_refs");
  out << "5";  // "reset the peak resident set size to the current one" (proc(5))
  out.flush();
  return bool(out);
}

}  // namespace stun
