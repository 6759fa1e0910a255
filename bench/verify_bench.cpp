// Geometric verification's speed: SIFT on 640 x 480 images (images/s) and
// pair verification (ratio-test matching and USAC MAGSAC++ for a
// fundamental matrix, pairs/s), on the two cores, against OpenCV's own
// Python bindings doing the same work on the same images in the same run
// (bench/verify_reference.py, the anchor). Each side runs each phase three
// times and keeps its best. Prints its figures and the ratios. The images are the synthetic city's,
// rendered along a street: each one and the next overlap, as a query and its match do.
//
//   bench_verify [images]    (default 60)

#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "bench/bench_support.h"
#include "core/synth/city.h"
#include "core/synth/render.h"
#include "core/util/threads.h"
#include "core/verify/local_features.h"

using namespace stun;
namespace fs = std::filesystem;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// `n` views 640 x 480 along the city's streets, each 1.5 m after the last.
std::vector<cv::Mat> street_views(int n) {
  const auto city = synth::City::generate(synth::CityParams{});
  const auto& streets = city->streets();
  std::vector<cv::Mat> out;
  for (size_t s = 0; s < streets.size() && int(out.size()) < n; ++s) {
    const auto& st = streets[s];
    const double len = std::hypot(st.x1 - st.x0, st.y1 - st.y0);
    for (double d = 5; d + 5 < len && int(out.size()) < n; d += 1.5) {
      synth::Camera cam;
      cam.x = st.x0 + (st.x1 - st.x0) * d / len;
      cam.y = st.y0 + (st.y1 - st.y0) * d / len;
      cam.heading = std::atan2(st.y1 - st.y0, st.x1 - st.x0) + 0.6;  // towards the facades
      cam.width = 640;
      cam.height = 480;
      out.push_back(synth::render_view(*city, cam, synth::Conditions{}).image);
    }
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  const int n = argc > 1 ? std::atoi(argv[1]) : 60;
  const int threads = stun::hardware_threads();
  omp_set_num_threads(threads);
  cv::setNumThreads(1);  // the images in parallel, each on one thread
  const std::vector<cv::Mat> images = street_views(n);
  const fs::path dir =
      fs::temp_directory_path() / ("stun_verify_bench_" + std::to_string(getpid()));
  fs::create_directories(dir);
  for (size_t i = 0; i < images.size(); ++i)
    cv::imwrite((dir / ("view" + std::to_string(1000 + i) + ".png")).string(), images[i]);

  // SIFT on every image; then each image against the next.
  const FeatureOptions fo;
  const MatchOptions mo;
  // Each phase three times; the best time counts (the machine is shared).
  std::vector<LocalFeatures> features(images.size());
  double extract_s = 1e300, verify_s = 1e300;
  for (int round = 0; round < 3; ++round) {
    const auto t0 = std::chrono::steady_clock::now();
#pragma omp parallel for schedule(dynamic, 1)
    for (int i = 0; i < int(images.size()); ++i)
      features[size_t(i)] = extract_features(images[size_t(i)], fo);
    extract_s = std::min(extract_s, seconds_since(t0));
  }
  long total_features = 0;
  for (const auto& f : features) total_features += f.size();
  const int pairs = int(images.size()) - 1;
  std::vector<int> inliers(static_cast<size_t>(pairs));
  for (int round = 0; round < 3; ++round) {
    const auto t0 = std::chrono::steady_clock::now();
#pragma omp parallel for schedule(dynamic, 1)
    for (int i = 0; i < pairs; ++i)
      inliers[size_t(i)] = verify_pair(features[size_t(i)], features[size_t(i) + 1], mo).inliers;
    verify_s = std::min(verify_s, seconds_since(t0));
  }
  long total_inliers = 0;
  for (int v : inliers) total_inliers += v;

  const double ours_images = double(images.size()) / extract_s;
  const double ours_pairs = double(pairs) / verify_s;
  std::printf(
      "images: %zu views 640 x 480 of the synthetic city, %.0f SIFT features each on "
      "average; %d threads\n",
      images.size(), double(total_features) / double(images.size()), threads);
  std::printf("stun      SIFT %7.1f images/s   verification %7.1f pairs/s   (mean inliers %.1f)\n",
              ours_images, ours_pairs, double(total_inliers) / pairs);
  try {
    const std::string out = bench::run(bench::python() + " " + STUN_VERIFY_REFERENCE + " " +
                                       dir.string() + " " + std::to_string(threads));
    double py_images = 0, py_pairs = 0, py_inliers = 0;
    if (std::sscanf(out.c_str(), "%lf %lf %lf", &py_images, &py_pairs, &py_inliers) == 3) {
      std::printf(
          "OpenCV's Python bindings (cv2) %7.1f images/s   verification %7.1f pairs/s   "
          "(mean inliers %.1f)\n",
          py_images, py_pairs, py_inliers);
      std::printf("ratio (stun / cv2): SIFT %.2fx, verification %.2fx\n", ours_images / py_images,
                  ours_pairs / py_pairs);
    } else {
      std::printf("the cv2 anchor printed: %s\n", out.c_str());
    }
  } catch (const std::exception& e) {
    std::printf("no cv2 anchor (python3-opencv, scripts/setup.sh --bench): %s\n", e.what());
  }
  fs::remove_all(dir);
  return 0;
}
