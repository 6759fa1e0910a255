#include "core/jobs/verify_job.h"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <list>
#include <optional>
#include <unordered_map>

#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>

#include "core/eval/histogram_spread.h"  // read_image
#include "core/io/place_dataset.h"
#include "core/io/run_file_rows.h"  // store_verification
#include "core/util/clock.h"
#include "core/util/error.h"
#include "core/util/threads.h"
#include "core/verify/feature_cache.h"

namespace stun {
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;
double elapsed(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Images per committed batch of extraction, queries per block of pairs.
constexpr size_t kImageBatch = 48;
constexpr int64_t kQueryBlock = 256;
// Database features kept in memory between blocks of queries.
constexpr size_t kFeatureBytes = size_t(512) << 20;
constexpr size_t kMissingListed = 10;

// One image the job needs: its path, and its cache entry (-1: missing).
struct Needed {
  fs::path path;
  int64_t entry = -1;
};

// OpenCV's own threads off while the images run in parallel (each one on
// one thread), restored after.
class OpenCvThreads {
 public:
  OpenCvThreads() : saved_(cv::getNumThreads()) { cv::setNumThreads(1); }
  ~OpenCvThreads() { cv::setNumThreads(saved_); }
  OpenCvThreads(const OpenCvThreads&) = delete;
  OpenCvThreads& operator=(const OpenCvThreads&) = delete;

 private:
  int saved_;
};

// Database features by entry, the least recently used dropped past a size.
class FeatureLru {
 public:
  explicit FeatureLru(const FeatureCache& cache) : cache_(cache) {}
  const LocalFeatures& get(int64_t entry) {
    const auto it = index_.find(entry);
    if (it != index_.end()) {
      order_.splice(order_.begin(), order_, it->second);
      return it->second->second;
    }
    order_.emplace_front(entry, cache_.load(entry));
    index_[entry] = order_.begin();
    bytes_ += size_of(order_.front().second);
    while (bytes_ > kFeatureBytes && order_.size() > 1) {
      bytes_ -= size_of(order_.back().second);
      index_.erase(order_.back().first);
      order_.pop_back();
    }
    return order_.front().second;
  }

 private:
  static size_t size_of(const LocalFeatures& f) {
    return f.points.total() * f.points.elemSize() +
           f.descriptors.total() * f.descriptors.elemSize();
  }
  const FeatureCache& cache_;
  std::list<std::pair<int64_t, LocalFeatures>> order_;
  std::unordered_map<int64_t, std::list<std::pair<int64_t, LocalFeatures>>::iterator> index_;
  size_t bytes_ = 0;
};

std::string cache_settings(const FeatureOptions& f) {
  // The library's version too: another OpenCV may find other features.
  return f.describe() + "; OpenCV " + CV_VERSION;
}

}  // namespace

std::vector<std::string> VerifyResult::summary() const {
  std::vector<std::string> out;
  char buf[256];
  std::snprintf(buf, sizeof buf, "features: %lld images (%lld from the cache) in %.1f s",
                static_cast<long long>(images), static_cast<long long>(images_cached),
                feature_seconds);
  out.emplace_back(buf);
  std::snprintf(buf, sizeof buf, "pairs: %lld (%lld from the cache) in %.1f s",
                static_cast<long long>(pairs), static_cast<long long>(pairs_cached), pair_seconds);
  out.emplace_back(buf);
  out.push_back("feature cache: " + cache.string());
  return out;
}

void VerifyRequest::describe(OptionSink& sink) {
  using Doc = OptionDoc;
  sink.text(Doc("method", "NAME", "the stored method whose top-k to verify"), method);
  sink.integer(
      Doc("k", "K", "matches verified per query (at most the method's K)").in_range(1, 1000), k);
  sink.text(Doc("features", "KIND", "local features", {"sift", "orb"}), features);
  sink.integer(Doc("max-features", "N", "features per image at most").in_range(16, 100000),
               max_features);
  sink.real(Doc("upscale", "F",
                "resize each image by F before extraction (small images give more features "
                "upscaled)")
                .in_range(0.25, 8),
            upscale);
  sink.text(Doc("model", "MODEL", "the geometric model fitted to the matches",
                {"fundamental", "homography"}),
            model);
  sink.real(
      Doc("ratio", "R", "the ratio test: nearest over second nearest below R").in_range(0.05, 1),
      ratio);
  sink.real(Doc("threshold", "PX",
                "the fit's inlier threshold in pixels (at the extraction's "
                "resolution)")
                .in_range(0.1, 100),
            threshold_px);
  sink.path(
      Doc("cache", "FILE", "the feature cache (HDF5; default: <run folder>/<dataset>.features.h5)"),
      cache);
}

VerifyOptions VerifyRequest::options() const {
  VerifyOptions o;
  o.method = method;
  o.k = k;
  o.features.kind = parse_feature_kind(features);
  o.features.max_features = max_features;
  o.features.upscale = upscale;
  o.matching.model = parse_geometric_model(model);
  o.matching.ratio = ratio;
  o.matching.threshold_px = threshold_px;
  o.cache = cache;
  return o;
}

fs::path default_feature_cache(const fs::path& run_path, const RunFile& run) {
  std::string name;
  for (const char c : run.dataset.name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '-' || c == '_' || c == '.';
    name += ok ? c : '_';
  }
  if (name.empty() || name.find_first_not_of("._") == std::string::npos) name = "dataset";
  const fs::path folder = run_path.has_parent_path() ? run_path.parent_path() : fs::path(".");
  return folder / (name + ".features.h5");
}

VerifyResult verify_run(const RunFile& run, const fs::path& run_path, const VerifyOptions& opt,
                        const JobContext& ctx) {
  const MethodRecord* m = run.find_method(opt.method);
  if (!m) {
    std::string known;
    for (const auto& k : run.methods)
      if (!k.is_derived()) known += (known.empty() ? "" : ", ") + k.name;
    throw StunError(run_path.string() + ": no method '" + opt.method +
                    "' to verify (the run stores: " + known + ")");
  }
  if (m->is_derived())
    throw StunError(run_path.string() + ": '" + opt.method +
                    "' is derived; verify its base method '" + m->base + "'");
  const int64_t nq = run.dataset.num_queries(), big_k = m->retrieval.k();
  if (opt.k < 1 || opt.k > big_k)
    throw StunError(run_path.string() + ": --k " + std::to_string(opt.k) + " is outside 1.." +
                    std::to_string(big_k) + " ('" + opt.method + "' stores its top " +
                    std::to_string(big_k) + ")");
  const int64_t k = opt.k;
  const int threads = opt.threads > 0 ? opt.threads : thread_count();

  VerifyResult res;
  res.cache = opt.cache.empty() ? default_feature_cache(run_path, run) : opt.cache;
  FeatureCache cache(res.cache);
  res.notes = cache.notes();
  const std::string settings = cache_settings(opt.features);
  const std::string matching = opt.matching.describe();

  // The images: every query, then the database images among the top-k.
  std::vector<Needed> images;
  std::vector<int64_t> q_image(static_cast<size_t>(nq)),
      db_image(static_cast<size_t>(run.dataset.num_db()), -1);
  for (int64_t q = 0; q < nq; ++q) {
    q_image[size_t(q)] = int64_t(images.size());
    images.push_back({dataset_image_path(run.dataset.q_root, run.dataset.q_images[size_t(q)])});
  }
  for (int64_t q = 0; q < nq; ++q) {
    for (int64_t j = 0; j < k; ++j) {
      const int64_t d = m->retrieval.preds(q, j);
      if (db_image[size_t(d)] >= 0) continue;
      db_image[size_t(d)] = int64_t(images.size());
      images.push_back({dataset_image_path(run.dataset.db_root, run.dataset.db_images[size_t(d)])});
    }
  }
  res.images = int64_t(images.size());

  // Features: from the cache, or computed in batches and committed.
  const auto t0 = Clock::now();
  std::vector<size_t> todo;
  std::vector<ImageStamp> stamps(images.size());
  for (size_t i = 0; i < images.size(); ++i) {
    const std::string key = images[i].path.string();
    stamps[i] = images[i].path.empty() ? ImageStamp{} : stamp_of(images[i].path);
    const int64_t e = stamps[i].exists() ? cache.find(key, stamps[i], settings) : -1;
    if (e >= 0) {
      images[i].entry = e;
      ++res.images_cached;
    } else {
      todo.push_back(i);
    }
  }
  auto missing = [&](const std::string& why) {
    ++res.images_missing;
    if (res.missing.size() < kMissingListed) res.missing.push_back(why);
  };
  {
    const OpenCvThreads one_each;
    for (size_t b = 0; b < todo.size(); b += kImageBatch) {
      ctx.check_stop();
      ctx.report("local features", double(res.images_cached + int64_t(b)), double(res.images));
      const size_t n = std::min(kImageBatch, todo.size() - b);
      std::vector<std::optional<LocalFeatures>> got(n);
      std::vector<std::string> why(n);
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads)
      for (size_t i = 0; i < n; ++i) {
        const Needed& img = images[todo[b + i]];
        try {
          if (img.path.empty()) throw StunError("an image name that leaves its root");
          got[i] = extract_features(read_image(img.path), opt.features);
        } catch (const StunError& e) {
          why[i] = e.what();
        } catch (const cv::Exception& e) {
          why[i] = img.path.string() + ": " + e.what();
        }
      }
      for (size_t i = 0; i < n; ++i) {
        const size_t at = todo[b + i];
        if (got[i])
          images[at].entry = cache.add(images[at].path.string(), stamps[at], settings, *got[i]);
        else
          missing(why[i]);
      }
      cache.commit();
    }
  }
  res.feature_seconds = elapsed(t0);
  ctx.report("local features", double(res.images), double(res.images));

  // Pairs, a block of queries at a time.
  const auto t1 = Clock::now();
  VerificationRecord& rec = res.record;
  rec.method = opt.method;
  rec.features = opt.features.describe();
  rec.matching = matching;
  rec.inliers = MatrixI64(nq, k, -1);
  res.pairs = nq * k;
  FeatureLru lru(cache);
  for (int64_t q0 = 0; q0 < nq; q0 += kQueryBlock) {
    ctx.check_stop();
    ctx.report("geometric verification", double(q0 * k), double(res.pairs));
    const int64_t q1 = std::min(nq, q0 + kQueryBlock);
    struct Work {
      int64_t q, j, ea, eb;
    };
    std::vector<Work> work;
    for (int64_t q = q0; q < q1; ++q) {
      const int64_t ea = images[size_t(q_image[size_t(q)])].entry;
      for (int64_t j = 0; j < k; ++j) {
        const int64_t d = m->retrieval.preds(q, j);
        const int64_t eb = images[size_t(db_image[size_t(d)])].entry;
        if (ea < 0 || eb < 0) {
          ++res.pairs_missing;
          continue;
        }
        if (const std::optional<int> c = cache.find_pair(ea, eb, matching)) {
          rec.inliers(q, j) = *c;
          ++res.pairs_cached;
          continue;
        }
        work.push_back({q, j, ea, eb});
      }
    }
    if (work.empty()) continue;
    // Features read on this thread (HDF5 is not called in parallel).
    std::unordered_map<int64_t, LocalFeatures> queries;
    for (const Work& w : work) {
      if (!queries.count(w.ea)) queries.emplace(w.ea, cache.load(w.ea));
    }
    // The block's database features stay pinned in a local copy: the LRU
    // may drop an entry while the block still needs it.
    std::unordered_map<int64_t, LocalFeatures> pinned;
    for (const Work& w : work) {
      if (!pinned.count(w.eb)) pinned.emplace(w.eb, lru.get(w.eb));
    }
    std::vector<int> counts(work.size(), 0);
    std::vector<std::string> errors(work.size());
    {
      const OpenCvThreads one_each;
#pragma omp parallel for schedule(dynamic, 4) num_threads(threads)
      for (size_t i = 0; i < work.size(); ++i) {
        try {
          counts[i] =
              verify_pair(queries.at(work[i].ea), pinned.at(work[i].eb), opt.matching).inliers;
        } catch (const StunError& e) {
          errors[i] = e.what();
        } catch (const cv::Exception& e) {
          errors[i] = e.what();
        }
      }
    }
    for (size_t i = 0; i < work.size(); ++i) {
      if (!errors[i].empty())
        throw StunError("geometric verification of query " + std::to_string(work[i].q) +
                        " with its match " + std::to_string(work[i].j + 1) + ": " + errors[i]);
      rec.inliers(work[i].q, work[i].j) = counts[i];
      cache.add_pair(work[i].ea, work[i].eb, matching, counts[i]);
    }
    cache.commit();
  }
  res.pair_seconds = elapsed(t1);
  ctx.report("geometric verification", double(res.pairs), double(res.pairs));
  rec.created = utc_now_iso8601();
  if (res.images_missing > 0) {
    std::string list;
    for (const std::string& w : res.missing) list += "\n  " + w;
    res.notes.push_back(
        std::to_string(res.images_missing) + " of " + std::to_string(res.images) +
        " images could not be read; their " + std::to_string(res.pairs_missing) +
        " pairs are recorded as missing (-1) and count as 0 inliers. First:" + list);
  }
  return res;
}

VerifyResult verify_run_file(const fs::path& run_path, const VerifyOptions& opt,
                             const JobContext& ctx) {
  const RunFile run = read_run_file(run_path, RunReadOptions(false));
  VerifyResult res = verify_run(run, run_path, opt, ctx);
  ctx.check_stop();
  ctx.report("writing the run file", 0, 1);
  store_verification(run_path, res.record, ctx);
  ctx.report("writing the run file", 1, 1);
  return res;
}

}  // namespace stun
