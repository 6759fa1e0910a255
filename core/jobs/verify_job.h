#pragma once
// Geometric verification of a run's method (docs/metrics.md, "Geometric
// verification"; `stun verify`, the GUI's Methods > Verify): local features
// of every query and of every database image in the method's top-k, then the
// robust fit of each query with each of its k matches. The inlier counts go
// into the run file as /verification/<method>, from which the methods
// `<method>:inliers` and `<method>:rerank` are derived on opening
// (core/jobs/derived_methods.h).
//
// Features and verified pairs are kept in the dataset's feature cache
// (core/verify/feature_cache.h), committed every few dozen images, so a
// stopped or killed job resumes where it was and a rerun with the same
// settings reads what it computed before. Memory stays bounded: features are
// read back one block of queries at a time.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/io/run_file.h"
#include "core/util/options.h"
#include "core/util/progress.h"
#include "core/verify/local_features.h"

namespace stun {

struct VerifyOptions {
  std::string method = "teacher";  // a stored method of the run
  int64_t k = 10;                  // matches per query (at most the method's K)
  FeatureOptions features;
  MatchOptions matching;
  std::filesystem::path cache;  // empty: default_feature_cache()
  int threads = 0;              // 0: every core
};

// The settings as options, described once for `stun verify` and the GUI's
// dialog (core/util/options.h).
struct VerifyRequest {
  std::string method = "teacher";
  int64_t k = 10;
  std::string features = "sift";
  int max_features = 4000;
  double upscale = 1.0;
  std::string model = "fundamental";
  double ratio = 0.8;
  double threshold_px = 3.0;
  std::filesystem::path cache;

  void describe(OptionSink& sink);
  // Throws StunError for a value the options' checks let through but the
  // extractor refuses.
  VerifyOptions options() const;
};

struct VerifyResult {
  VerificationRecord record;
  std::filesystem::path cache;
  int64_t images = 0;                // distinct images needed (queries and matches)
  int64_t images_cached = 0;         // of those, features read from the cache
  int64_t images_missing = 0;        // could not be read or decoded
  int64_t pairs = 0;                 // Nq x k
  int64_t pairs_cached = 0;          // inlier counts read from the cache
  int64_t pairs_missing = 0;         // an image of the pair missing: recorded as -1
  std::vector<std::string> missing;  // the first few unreadable images, each with why
  std::vector<std::string> notes;    // the cache moved aside, missing images
  double feature_seconds = 0, pair_seconds = 0;
  // Lines for a terminal or a log.
  std::vector<std::string> summary() const;
};

// `<run's folder>/<dataset name>.features.h5` (the name reduced to letters,
// digits, '-', '_' and '.'): one cache per dataset, shared by its splits'
// runs in one folder.
std::filesystem::path default_feature_cache(const std::filesystem::path& run_path,
                                            const RunFile& run);

// Verifies `run` (its file read with or without descriptors) and returns
// the record, without writing it. Throws StunError for a method the run does
// not store, a k outside 1..K, an unusable cache; Cancelled when ctx.stop
// says so (what was computed stays in the cache).
VerifyResult verify_run(const RunFile& run, const std::filesystem::path& run_path,
                        const VerifyOptions& opt, const JobContext& ctx = {});

// verify_run on the run file, then the record stored in it
// (store_verification: atomic, replacing the method's earlier one).
VerifyResult verify_run_file(const std::filesystem::path& run_path, const VerifyOptions& opt,
                             const JobContext& ctx = {});

}  // namespace stun
