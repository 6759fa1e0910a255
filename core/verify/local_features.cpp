#include "core/verify/local_features.h"

#include <cblas.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "core/eval/pixel_baseline.h"  // grey_image
#include "core/util/error.h"

namespace stun {
namespace {

// The two nearest features of b for every feature of a (squared L2), by
// blocks of a's rows: |x - y|^2 = |x|^2 + |y|^2 - 2 x.y, the products on the BLAS.
void two_nearest_l2(const cv::Mat& a, const cv::Mat& b, std::vector<int>& best,
                    std::vector<float>& d1, std::vector<float>& d2) {
  const int na = a.rows, nb = b.rows, dim = a.cols;
  best.assign(size_t(na), -1);
  d1.assign(size_t(na), std::numeric_limits<float>::infinity());
  d2.assign(size_t(na), std::numeric_limits<float>::infinity());
  std::vector<float> nb2(static_cast<size_t>(nb));
  for (int j = 0; j < nb; ++j) {
    const float* y = b.ptr<float>(j);
    float s = 0;
    for (int k = 0; k < dim; ++k) s += y[k] * y[k];
    nb2[size_t(j)] = s;
  }
  constexpr int kBlock = 512;
  std::vector<float> dot(size_t(std::min(na, kBlock)) * size_t(nb));
  for (int i0 = 0; i0 < na; i0 += kBlock) {
    const int rows = std::min(kBlock, na - i0);
    cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, rows, nb, dim, 1.0f, a.ptr<float>(i0),
                int(a.step1()), b.ptr<float>(0), int(b.step1()), 0.0f, dot.data(), nb);
    for (int r = 0; r < rows; ++r) {
      const int i = i0 + r;
      const float* x = a.ptr<float>(i);
      float na2 = 0;
      for (int k = 0; k < dim; ++k) na2 += x[k] * x[k];
      const float* row = dot.data() + size_t(r) * size_t(nb);
      float b1 = std::numeric_limits<float>::infinity(), b2 = b1;
      int j1 = -1;
      for (int j = 0; j < nb; ++j) {
        const float d = std::max(0.0f, na2 + nb2[size_t(j)] - 2.0f * row[j]);
        if (d < b1) {
          b2 = b1;
          b1 = d;
          j1 = j;
        } else if (d < b2) {
          b2 = d;
        }
      }
      best[size_t(i)] = j1;
      d1[size_t(i)] = b1;
      d2[size_t(i)] = b2;
    }
  }
}

}  // namespace

std::string to_string(FeatureKind k) { return k == FeatureKind::Sift ? "sift" : "orb"; }

FeatureKind parse_feature_kind(const std::string& s) {
  if (s == "sift") return FeatureKind::Sift;
  if (s == "orb") return FeatureKind::Orb;
  throw StunError("features must be sift or orb, got '" + s + "'");
}

std::string to_string(GeometricModel m) {
  return m == GeometricModel::Fundamental ? "fundamental" : "homography";
}

GeometricModel parse_geometric_model(const std::string& s) {
  if (s == "fundamental") return GeometricModel::Fundamental;
  if (s == "homography") return GeometricModel::Homography;
  throw StunError("the model must be fundamental or homography, got '" + s + "'");
}

std::string FeatureOptions::describe() const {
  char buf[128];
  std::snprintf(buf, sizeof buf, "%s, at most %d features, upscale %g", to_string(kind).c_str(),
                max_features, upscale);
  return buf;
}

std::string MatchOptions::describe() const {
  char buf[192];
  std::snprintf(buf, sizeof buf,
                "ratio %g, %s by USAC MAGSAC++ (threshold %g px, confidence %g, at most %d "
                "iterations), at least %d matches",
                ratio, to_string(model).c_str(), threshold_px, confidence, max_iterations,
                min_matches);
  return buf;
}

LocalFeatures extract_features(const cv::Mat& image, const FeatureOptions& opt) {
  if (image.empty()) throw StunError("local features: the image is empty");
  if (!(opt.upscale > 0.0 && opt.upscale <= 16.0))
    throw StunError("local features: upscale must be in (0, 16]");
  cv::Mat grey = grey_image(image);
  if (grey.depth() != CV_8U) grey.convertTo(grey, CV_8U);
  LocalFeatures f;
  f.width = grey.cols;
  f.height = grey.rows;
  f.scale = opt.upscale;
  if (opt.upscale != 1.0)
    cv::resize(grey, grey, cv::Size(), opt.upscale, opt.upscale,
               opt.upscale > 1.0 ? cv::INTER_CUBIC : cv::INTER_AREA);
  std::vector<cv::KeyPoint> keys;
  cv::Mat desc;
  if (opt.kind == FeatureKind::Sift) {
    cv::SIFT::create(opt.max_features)->detectAndCompute(grey, cv::noArray(), keys, desc);
    if (!desc.empty() && desc.type() != CV_32F) desc.convertTo(desc, CV_32F);
  } else {
    cv::ORB::create(opt.max_features)->detectAndCompute(grey, cv::noArray(), keys, desc);
  }
  f.points.create(int(keys.size()), 2, CV_32F);
  for (size_t i = 0; i < keys.size(); ++i) {
    f.points.at<float>(int(i), 0) = keys[i].pt.x;
    f.points.at<float>(int(i), 1) = keys[i].pt.y;
  }
  f.descriptors = desc.empty() ? cv::Mat(0, opt.kind == FeatureKind::Sift ? 128 : 32,
                                         opt.kind == FeatureKind::Sift ? CV_32F : CV_8U)
                               : desc;
  return f;
}

PairVerification verify_pair(const LocalFeatures& a, const LocalFeatures& b,
                             const MatchOptions& opt) {
  if (a.descriptors.type() != b.descriptors.type() || a.descriptors.cols != b.descriptors.cols)
    throw StunError("geometric verification: the two images' features are of different kinds");
  PairVerification v;
  if (a.size() < 2 || b.size() < 2) return v;
  const double r2 = opt.ratio * opt.ratio;
  if (a.descriptors.type() == CV_32F) {
    std::vector<int> best;
    std::vector<float> d1, d2;
    two_nearest_l2(a.descriptors, b.descriptors, best, d1, d2);
    for (int i = 0; i < a.size(); ++i)
      if (best[size_t(i)] >= 0 && double(d1[size_t(i)]) < r2 * double(d2[size_t(i)]))
        v.matches.emplace_back(i, best[size_t(i)]);
  } else {
    std::vector<std::vector<cv::DMatch>> knn;
    cv::BFMatcher(cv::NORM_HAMMING).knnMatch(a.descriptors, b.descriptors, knn, 2);
    for (const auto& m : knn)
      if (m.size() == 2 && m[0].distance < opt.ratio * m[1].distance)
        v.matches.emplace_back(m[0].queryIdx, m[0].trainIdx);
  }
  v.inlier.assign(v.matches.size(), 0);
  if (int(v.matches.size()) < std::max(opt.min_matches, 8)) return v;
  std::vector<cv::Point2f> pa, pb;
  pa.reserve(v.matches.size());
  pb.reserve(v.matches.size());
  for (const auto& [i, j] : v.matches) {
    pa.emplace_back(a.points.at<float>(i, 0), a.points.at<float>(i, 1));
    pb.emplace_back(b.points.at<float>(j, 0), b.points.at<float>(j, 1));
  }
  std::vector<uchar> mask;
  cv::Mat model;
  try {
    if (opt.model == GeometricModel::Fundamental)
      model = cv::findFundamentalMat(pa, pb, cv::USAC_MAGSAC, opt.threshold_px, opt.confidence,
                                     opt.max_iterations, mask);
    else
      model = cv::findHomography(pa, pb, cv::USAC_MAGSAC, opt.threshold_px, mask,
                                 opt.max_iterations, opt.confidence);
  } catch (const cv::Exception&) {
    return v;  // a degenerate configuration (all points on a line): no model, no inliers
  }
  if (model.empty() || mask.size() != v.matches.size()) return v;
  for (size_t k = 0; k < mask.size(); ++k) {
    v.inlier[k] = mask[k] ? 1 : 0;
    v.inliers += mask[k] ? 1 : 0;
  }
  return v;
}

}  // namespace stun
