#pragma once
// The feature cache of geometric verification (docs/formats.md, "Feature
// cache"): one HDF5 file per dataset holding every image's local features,
// keyed by the image's path, its file's size and modification time and the
// extractor's settings, so a changed image or a changed setting gives a new
// entry and the old one is never used again. It also keeps each verified
// pair's inlier count, keyed by the two entries and the matching settings,
// so a rerun (or a resumed run) verifies only what it has not seen.
//
// Entries are appended and written to disk by commit(), which then records
// how many are complete; a process killed between commits loses only what
// it added since the last one. Only the index (one row per image) is held in
// memory; features are read back from the file one image at a time.

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/verify/local_features.h"

namespace stun {

// What identifies an image file's content without reading it.
struct ImageStamp {
  int64_t size = -1;     // bytes; -1: no such regular file
  int64_t mtime_ns = 0;  // modification time, nanoseconds since the epoch
  bool exists() const { return size >= 0; }
};
ImageStamp stamp_of(const std::filesystem::path& image);

class FeatureCache {
 public:
  // Opens `file`, or creates it (and its folder) when absent. A file that
  // cannot be read as a feature cache (damaged, or another kind of file) is
  // moved aside to `<file>.damaged`, a note says so, and the cache starts
  // empty. Throws StunError naming the file when it cannot be created, or
  // is held open by another process.
  explicit FeatureCache(const std::filesystem::path& file);
  ~FeatureCache();
  FeatureCache(const FeatureCache&) = delete;
  FeatureCache& operator=(const FeatureCache&) = delete;

  const std::filesystem::path& path() const;
  // What happened on opening (a damaged file moved aside).
  const std::vector<std::string>& notes() const;

  // The entry of `image` for this stamp and these settings, or -1.
  int64_t find(const std::string& image, const ImageStamp& stamp,
               const std::string& settings) const;
  // Adds features of `image` (found with `settings`); returns the entry's
  // number. Later finds return it; the file holds it after commit().
  int64_t add(const std::string& image, const ImageStamp& stamp, const std::string& settings,
              const LocalFeatures& features);
  // The features of a committed or added entry. Throws StunError naming the
  // file when its data cannot be read.
  LocalFeatures load(int64_t entry) const;
  int64_t entries() const;

  // The inlier count recorded for entries (a, b) under `matching`.
  std::optional<int> find_pair(int64_t a, int64_t b, const std::string& matching) const;
  void add_pair(int64_t a, int64_t b, const std::string& matching, int inliers);
  int64_t pairs() const;

  // Writes everything added since the last commit and records it as
  // complete, flushed to disk. Throws StunError naming the file.
  void commit();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stun
