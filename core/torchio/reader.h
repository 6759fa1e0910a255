#pragma once
// The torch.save reader's common ground (internal to core/torchio): the
// bounds on what a file may ask of it, the error it throws inside (the
// public functions add the file name), little-endian reads and random
// access to the file with every read checked against its size.

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <system_error>
#include <vector>

namespace stun::torchio {

// Bounds on what a file may ask of the reader. Real state dicts stay far below
// them (a ResNet-50 checkpoint with optimizer state: 1,000 entries, a 60 kB
// pickle, 20k pickle objects).
constexpr uint64_t kMaxZipEntries = uint64_t(1) << 20;
constexpr uint64_t kMaxPickleBytes = uint64_t(256) << 20;
constexpr size_t kMaxStack = size_t(1) << 20;
constexpr size_t kMaxMarks = size_t(1) << 16;
constexpr size_t kMaxMemo = size_t(1) << 22;
constexpr size_t kMaxObjects = size_t(1) << 22;
constexpr size_t kMaxContainerItems = size_t(1) << 24;
constexpr size_t kMaxGlobalLine = 512;
constexpr size_t kMaxDims = 64;
// A view may have more elements than its storage only through zero strides
// (an expanded tensor); its contiguous copy is limited to this many elements.
constexpr int64_t kMaxExpandedElements = int64_t(1) << 26;
// Deflate cannot compress better than about 1032:1.
constexpr uint64_t kMaxDeflateRatio = 1100;

// Thrown inside the reader; read_torch_file adds the file name.
struct Malformed {
  std::string message;
};

[[noreturn]] inline void fail(std::string message) { throw Malformed{std::move(message)}; }

inline uint16_t le16(const uint8_t* p) { return uint16_t(p[0] | (p[1] << 8)); }
inline uint32_t le32(const uint8_t* p) {
  return uint32_t(p[0]) | (uint32_t(p[1]) << 8) | (uint32_t(p[2]) << 16) | (uint32_t(p[3]) << 24);
}
inline uint64_t le64(const uint8_t* p) { return uint64_t(le32(p)) | (uint64_t(le32(p + 4)) << 32); }

// a + b, failing instead of wrapping around.
inline uint64_t checked_add(uint64_t a, uint64_t b, const char* what) {
  if (a > std::numeric_limits<uint64_t>::max() - b) fail(std::string(what) + " overflows");
  return a + b;
}

// Random access to the file, every read checked against its size.

class InputFile {
 public:
  explicit InputFile(const std::filesystem::path& path) : in_(path, std::ios::binary) {
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) fail("is a directory, not a file");
    if (!in_) fail("cannot open the file");
    in_.seekg(0, std::ios::end);
    const auto end = in_.tellg();
    if (end < 0) fail("cannot determine the file size");
    size_ = uint64_t(end);
  }

  uint64_t size() const { return size_; }

  void read(uint64_t offset, void* dst, uint64_t n) {
    if (offset > size_ || n > size_ - offset)
      fail("read of " + std::to_string(n) + " bytes at offset " + std::to_string(offset) +
           " goes past the end of the file (" + std::to_string(size_) +
           " bytes): the file is truncated or an offset is corrupted");
    if (n == 0) return;
    in_.clear();
    in_.seekg(std::streamoff(offset));
    in_.read(static_cast<char*>(dst), std::streamsize(n));
    if (!in_ || uint64_t(in_.gcount()) != n) fail("read error at offset " + std::to_string(offset));
  }

  std::vector<uint8_t> read(uint64_t offset, uint64_t n) {
    if (offset > size_ || n > size_ - offset) read(offset, nullptr, n);  // fails with the message
    std::vector<uint8_t> out(n);
    read(offset, out.data(), n);
    return out;
  }

 private:
  std::ifstream in_;
  uint64_t size_ = 0;
};

}  // namespace stun::torchio
