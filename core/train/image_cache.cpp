#include "core/train/image_cache.h"

namespace stun {

cv::Mat ImageCache::get(const std::string& key, const std::function<cv::Mat()>& decode) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = images_.find(key);
    if (it != images_.end()) {
      ++hits_;
      return it->second;
    }
    ++misses_;
  }
  // Decoded outside the lock: the loader threads decode in parallel. Two
  // threads asking for the same new image both decode it; the first keeps it.
  cv::Mat image = decode();
  const int64_t size = int64_t(image.total() * image.elemSize());
  std::lock_guard<std::mutex> lock(mutex_);
  if (bytes_ + size <= budget_ && images_.emplace(key, image).second) bytes_ += size;
  return image;
}

int64_t ImageCache::bytes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return bytes_;
}

int64_t ImageCache::hits() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return hits_;
}

int64_t ImageCache::misses() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return misses_;
}

}  // namespace stun
