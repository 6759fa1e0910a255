#pragma once
// The raw-pixel baseline: grey thumbnails compared by L2. A floor any learned
// descriptor must beat, and a gauge of how hard a dataset is.

#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/util/matrix.h"
#include "core/util/progress.h"

namespace stun {

// An 8-bit BGR or BGRA image as grey (OpenCV's luma weights); a grey one as is.
cv::Mat grey_image(const cv::Mat& image);

// size x size grey thumbnail (area interpolation), values in [0, 1], row-major.
std::vector<float> grey_thumbnail(const cv::Mat& image, int size = 16);

// Thumbnails of root/name for every name; throws StunError naming a missing
// or undecodable image.
MatrixF pixel_descriptors(const std::filesystem::path& root, const std::vector<std::string>& names,
                          int size = 16, const JobContext& ctx = {});

}  // namespace stun
