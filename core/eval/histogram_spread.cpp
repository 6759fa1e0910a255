#include "core/eval/histogram_spread.h"

#include <cmath>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <vector>

#include "core/util/error.h"

namespace stun {
namespace {

inline int grey_bin(double grey) {
  int v = int(std::floor(255.0 * grey));
  if (v < 0) v = 0;
  return v >= 254 ? 254 : v;  // 255 falls into the last bin [254, 255]
}

}  // namespace

std::array<double, 255> grey_histogram(const cv::Mat& image) {
  if (image.empty()) throw StunError("histogram spread: empty image");
  if (image.depth() != CV_8U) throw StunError("histogram spread: only 8-bit images are supported");
  const int ch = image.channels();
  if (ch != 1 && ch != 3 && ch != 4) {
    throw StunError("histogram spread: images must have 1, 3 or 4 channels, got " +
                    std::to_string(ch));
  }
  std::array<double, 255> hist{};
  for (int y = 0; y < image.rows; ++y) {
    const uint8_t* p = image.ptr<uint8_t>(y);
    for (int x = 0; x < image.cols; ++x, p += ch) {
      double grey;
      if (ch == 1) {
        grey = double(p[0]) / 255.0;
      } else {
        // scikit-image's rgb2gray on [0, 1] values; OpenCV stores B, G, R.
        const double r = double(p[2]) / 255.0, g = double(p[1]) / 255.0, b = double(p[0]) / 255.0;
        grey = 0.2125 * r + 0.7154 * g + 0.0721 * b;
      }
      hist[size_t(grey_bin(grey))] += 1.0;
    }
  }
  return hist;
}

double histogram_spread(const std::array<double, 255>& hist) {
  double total = 0.0;
  for (double h : hist) total += h;
  if (total <= 0.0) throw StunError("histogram spread: empty histogram");
  auto first_at_least = [&](double p) {
    double cum = 0.0;
    for (size_t i = 0; i < hist.size(); ++i) {
      cum += hist[i] / total;
      if (cum >= p) return int(i);
    }
    return int(hist.size()) - 1;
  };
  return double(first_at_least(0.75) - first_at_least(0.25)) / 255.0;
}

double histogram_spread(const cv::Mat& image) { return histogram_spread(grey_histogram(image)); }

cv::Mat read_image(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw StunError(path.string() + ": image file not found");
  }
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) throw StunError(path.string() + ": cannot read image: " + ec.message());
  if (size > kMaxImageFileBytes) {
    throw StunError(path.string() + ": image file of " + std::to_string(size) +
                    " bytes is larger than the " + std::to_string(kMaxImageFileBytes >> 20) +
                    " MB stun reads");
  }
  std::vector<uchar> bytes(size);
  {
    std::ifstream in(path, std::ios::binary);
    if (!in.read(reinterpret_cast<char*>(bytes.data()), std::streamsize(size)))
      throw StunError(path.string() + ": cannot read image file");
  }
  if (is_truncated_jpeg(bytes)) {
    throw StunError(path.string() +
                    ": truncated JPEG (its data ends before the end-of-image marker)");
  }
  cv::Mat img;
  try {
    img = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    // OpenCV refuses what its header declares (65500 x 65500 pixels is
    // past its limit) with an assertion.
    throw StunError(path.string() + ": cannot decode image: " + e.err);
  }
  if (img.empty())
    throw StunError(path.string() + ": cannot decode image (damaged or unsupported)");
  if (img.depth() == CV_16U) img.convertTo(img, CV_8U, 1.0 / 257.0);
  return img;
}

bool is_truncated_jpeg(const std::vector<unsigned char>& bytes) {
  const size_t n = bytes.size();
  if (n < 4 || bytes[0] != 0xFF || bytes[1] != 0xD8) return false;  // not a JPEG
  // Entropy-coded data stuffs every 0xFF with 0x00, so an 0xFF 0xD9 pair
  // after the first start-of-scan marker can only be the end-of-image.
  // (An EXIF thumbnail's own end-of-image lies before the scan.)
  size_t sos = 0;
  for (size_t i = 2; i + 1 < n; ++i) {
    if (bytes[i] == 0xFF && bytes[i + 1] == 0xDA) {
      sos = i;
      break;
    }
  }
  if (sos == 0) return true;  // no scan at all: a header and nothing more
  for (size_t i = n - 1; i > sos + 1; --i) {
    if (bytes[i] == 0xD9 && bytes[i - 1] == 0xFF) return false;
  }
  return true;
}

}  // namespace stun
