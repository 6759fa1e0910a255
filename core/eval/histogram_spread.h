#pragma once
// Histogram spread (HS) of an image, exactly as docs/metrics.md "Histogram
// spread (HS)" defines it.

#include <array>
#include <cstdint>
#include <filesystem>
#include <vector>

#include <opencv2/core.hpp>

namespace stun {

// 255-bin grey-level histogram (counts): v = floor(255 * grey), 255 in bin 254.
// Grey from colour (BGR or BGRA, 8-bit, OpenCV order) is
// 0.2125 R + 0.7154 G + 0.0721 B on [0,1]; grey input is value / 255.
std::array<double, 255> grey_histogram(const cv::Mat& image);

// HS = (i_0.75 - i_0.25) / 255 with i_p the first bin whose cumulative
// normalised count is >= p.
double histogram_spread(const std::array<double, 255>& hist);
double histogram_spread(const cv::Mat& image);

// Reads the image; throws StunError naming the file when it is missing,
// too large, a truncated JPEG, or cannot be decoded.
cv::Mat read_image(const std::filesystem::path& path);

// Image files larger than this are refused before they are read.
constexpr uint64_t kMaxImageFileBytes = uint64_t(512) << 20;

// True for a JPEG whose data stops before its end-of-image marker (a file
// cut short); libjpeg decodes those with only a warning.
bool is_truncated_jpeg(const std::vector<unsigned char>& bytes);

}  // namespace stun
