#pragma once
// A textured grey scene for the local-feature tests (header only), and a
// known homography to warp it by.

#include <cmath>
#include <cstdint>
#include <random>

#include <opencv2/imgproc.hpp>

namespace stun::testing {

// A 480 x 360 grey scene of random rectangles, discs and lines on a noisy
// ground: corners and blobs everywhere, as a facade has.
inline cv::Mat scene(uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> x(0, 479), y(0, 359), grey(0, 255), size(6, 40);
  cv::Mat img(360, 480, CV_8UC1);
  cv::randu(img, 100, 156);
  for (int i = 0; i < 90; ++i) {
    const cv::Point p(x(rng), y(rng));
    switch (i % 3) {
      case 0:
        cv::rectangle(img, p, p + cv::Point(size(rng), size(rng)), grey(rng), cv::FILLED);
        break;
      case 1:
        cv::circle(img, p, size(rng) / 2, grey(rng), cv::FILLED);
        break;
      default:
        cv::line(img, p, cv::Point(x(rng), y(rng)), grey(rng), 2);
    }
  }
  cv::GaussianBlur(img, img, cv::Size(3, 3), 0.8);
  return img;
}

inline cv::Matx33d known_homography() {
  // A mild perspective change: a rotation of 8 degrees, a scale of 0.9, a
  // shift, and a small projective term.
  const double c = std::cos(8 * CV_PI / 180), s = std::sin(8 * CV_PI / 180);
  return {0.9 * c, -0.9 * s, 40, 0.9 * s, 0.9 * c, 10, 1e-4, -5e-5, 1};
}

}  // namespace stun::testing
