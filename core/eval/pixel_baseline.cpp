#include "core/eval/pixel_baseline.h"

#include <opencv2/imgproc.hpp>

#include "core/eval/histogram_spread.h"
#include "core/util/error.h"

namespace stun {

cv::Mat grey_image(const cv::Mat& image) {
  cv::Mat grey;
  if (image.channels() == 3)
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  else if (image.channels() == 4)
    cv::cvtColor(image, grey, cv::COLOR_BGRA2GRAY);
  else
    grey = image;
  return grey;
}

std::vector<float> grey_thumbnail(const cv::Mat& image, int size) {
  STUN_CHECK_GT(size, 0, "thumbnail size must be positive");
  const cv::Mat grey = grey_image(image);
  cv::Mat small;
  cv::resize(grey, small, cv::Size(size, size), 0, 0, cv::INTER_AREA);
  std::vector<float> out(size_t(size) * size_t(size));
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x)
      out[size_t(y) * size_t(size) + size_t(x)] = float(small.at<uint8_t>(y, x)) / 255.0f;
  }
  return out;
}

MatrixF pixel_descriptors(const std::filesystem::path& root, const std::vector<std::string>& names,
                          int size, const JobContext& ctx) {
  MatrixF m(int64_t(names.size()), int64_t(size) * size);
  for (size_t i = 0; i < names.size(); ++i) {
    if ((i & 63) == 0) {
      ctx.check_stop();
      ctx.report("thumbnails", double(i), double(names.size()));
    }
    const cv::Mat img = read_image(root / names[i]);
    const std::vector<float> t = grey_thumbnail(img, size);
    std::copy(t.begin(), t.end(), m.row(int64_t(i)));
  }
  ctx.report("thumbnails", double(names.size()), double(names.size()));
  return m;
}

}  // namespace stun
