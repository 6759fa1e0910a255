#include "core/util/storage.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <new>

namespace stun::storage_detail {

void* allocate(size_t bytes) {
  constexpr size_t kAlign = 64;
  void* p = std::aligned_alloc(kAlign, (bytes + kAlign - 1) / kAlign * kAlign);
  if (!p) throw std::bad_alloc();
  return p;
}

void release(void* p) { std::free(p); }

Mapping map_private(const std::filesystem::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return {};
  struct stat st {};
  Mapping m;
  if (::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0) {
    const size_t length = size_t(st.st_size);
    // Private and writable: a write copies that page and never reaches the
    // file. Not MAP_POPULATE: on a writable private mapping it would copy
    // every page up front. The pages come from the page cache as they are
    // read, with the kernel asked to read ahead.
    void* p = ::mmap(nullptr, length, PROT_READ | PROT_WRITE, MAP_PRIVATE, fd, 0);
    if (p != MAP_FAILED) {
      ::madvise(p, length, MADV_WILLNEED);
      m.base = p;
      m.length = length;
    }
  }
  ::close(fd);
  return m;
}

void unmap(const Mapping& m) {
  if (m.base) ::munmap(m.base, m.length);
}

}  // namespace stun::storage_detail
