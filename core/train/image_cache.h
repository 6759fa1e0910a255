#pragma once
// Decoded training images kept in memory at the network's input size, so
// that a trainer decodes each image once, not once per epoch for the cache
// refresh, again for its batches and again for validation. Images are
// stored as 8-bit RGB at S x S (rgb_at_input_size in core/model/preprocess.h):
// 12 KB at 64 px, 117 KB at 200 px. Once the budget is spent, further images
// are decoded every time, as without a cache. Thread-safe: the loader
// threads share one cache.

#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <unordered_map>

#include <opencv2/core.hpp>

namespace stun {

// What the trainers give their cache: at most 2 GiB (Pittsburgh30k's
// training and validation images at 200 px are about 4 GB; the demo city's
// at 64 px 110 MB).
inline constexpr int64_t kTrainingImageCacheBytes = int64_t(2) << 30;

class ImageCache {
 public:
  explicit ImageCache(int64_t budget_bytes = kTrainingImageCacheBytes) : budget_(budget_bytes) {}

  // The image `key` names (a path and size): from memory, or made by
  // `decode` and kept while the budget allows. An exception from `decode`
  // propagates and nothing is kept.
  cv::Mat get(const std::string& key, const std::function<cv::Mat()>& decode);

  int64_t bytes() const;
  int64_t hits() const;
  int64_t misses() const;

 private:
  mutable std::mutex mutex_;
  std::unordered_map<std::string, cv::Mat> images_;
  int64_t budget_ = 0, bytes_ = 0, hits_ = 0, misses_ = 0;
};

}  // namespace stun
