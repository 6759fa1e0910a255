#pragma once
// Geometric verification of a query and one of its matches with local
// features (docs/metrics.md, "Geometric verification"): SIFT (default: OpenCV's
// settings, at most 4,000 per image) or ORB on each image, matched by the
// ratio test (nearest over second nearest below 0.8; L2 for SIFT, exact, by
// one matrix product on the BLAS; Hamming for ORB), then a robust fit of a
// fundamental matrix (default) or a homography with OpenCV's USAC, MAGSAC++
// (threshold 3 px at the resolution the features were found at, confidence
// 0.999). The inlier count is the number of matches the fit keeps; fewer
// than 8 ratio-test matches give 0.

#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

namespace stun {

enum class FeatureKind { Sift, Orb };
std::string to_string(FeatureKind k);                  // "sift", "orb"
FeatureKind parse_feature_kind(const std::string& s);  // throws StunError

enum class GeometricModel { Fundamental, Homography };
std::string to_string(GeometricModel m);                     // "fundamental", "homography"
GeometricModel parse_geometric_model(const std::string& s);  // throws StunError

struct FeatureOptions {
  FeatureKind kind = FeatureKind::Sift;
  int max_features = 4000;
  // The image is resized by this factor before extraction (1: as stored).
  // Small images (the synthetic city's 128 x 96) give more features upscaled.
  double upscale = 1.0;
  // The settings as one line, stored with cached features and results.
  std::string describe() const;
};

struct LocalFeatures {
  cv::Mat points;             // N x 2 float32 keypoint positions, at the extraction's resolution
  cv::Mat descriptors;        // N x 128 float32 (SIFT) or N x 32 uint8 (ORB)
  double scale = 1.0;         // extraction resolution over the stored image's
  int width = 0, height = 0;  // the stored image's size
  int size() const { return points.rows; }
};

// Features of an 8-bit grey or BGR image. Throws StunError for an empty image.
LocalFeatures extract_features(const cv::Mat& image, const FeatureOptions& opt);

struct MatchOptions {
  double ratio = 0.8;
  GeometricModel model = GeometricModel::Fundamental;
  double threshold_px = 3.0;
  double confidence = 0.999;
  int max_iterations = 10000;
  int min_matches = 8;
  std::string describe() const;
};

struct PairVerification {
  std::vector<std::pair<int, int>> matches;  // ratio-test matches: (feature in a, feature in b)
  std::vector<char> inlier;                  // per match: kept by the fit
  int inliers = 0;
};

// Ratio-test matches of `a` against `b` and the robust fit. Features of
// different kinds throw StunError.
PairVerification verify_pair(const LocalFeatures& a, const LocalFeatures& b,
                             const MatchOptions& opt);

}  // namespace stun
