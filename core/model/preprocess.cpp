#include "core/model/preprocess.h"

#include <opencv2/imgproc.hpp>

#include "core/util/error.h"

namespace stun {

torch::Tensor preprocess_image(const cv::Mat& image, int size) {
  return normalised_tensor(rgb_at_input_size(image, size));
}

cv::Mat rgb_at_input_size(const cv::Mat& image, int size) {
  STUN_CHECK_GT(size, 0, "preprocess_image: size must be positive");
  if (image.empty()) throw StunError("empty image");
  if (image.depth() != CV_8U)
    throw StunError("image is not 8-bit unsigned (OpenCV depth " + std::to_string(image.depth()) +
                    ")");

  cv::Mat rgb;
  switch (image.channels()) {
    case 3:
      cv::cvtColor(image, rgb, cv::COLOR_BGR2RGB);
      break;
    case 1:
      cv::cvtColor(image, rgb, cv::COLOR_GRAY2RGB);
      break;
    case 4:
      cv::cvtColor(image, rgb, cv::COLOR_BGRA2RGB);
      break;
    default:
      throw StunError("image has " + std::to_string(image.channels()) +
                      " channels (expected 1, 3 or 4)");
  }

  cv::Mat resized;
  if (rgb.cols == size && rgb.rows == size) {
    resized = rgb;
  } else {
    const bool shrinks = rgb.cols >= size && rgb.rows >= size;
    cv::resize(rgb, resized, cv::Size(size, size), 0, 0,
               shrinks ? cv::INTER_AREA : cv::INTER_LINEAR);
  }
  return resized;
}

torch::Tensor normalised_tensor(const cv::Mat& resized) {
  STUN_CHECK_EQ(resized.type(), CV_8UC3, "normalised_tensor: expects an 8-bit RGB image");
  STUN_CHECK_EQ(resized.rows, resized.cols, "normalised_tensor: expects a square image");
  STUN_CHECK_GT(resized.rows, 0, "normalised_tensor: expects a non-empty image");
  const int size = resized.rows;

  // Convert straight into the tensor's own memory (HWC), then normalise and
  // lay out as CHW; the result owns a fresh contiguous buffer.
  torch::Tensor hwc = torch::empty({size, size, 3}, torch::kFloat32);
  cv::Mat view(size, size, CV_32FC3, hwc.data_ptr<float>());
  resized.convertTo(view, CV_32FC3, 1.0 / 255.0);
  STUN_CHECK(view.data == hwc.data_ptr(), "convertTo reallocated its destination");

  const torch::Tensor mean = torch::tensor({kImageNetMean[0], kImageNetMean[1], kImageNetMean[2]});
  const torch::Tensor std = torch::tensor({kImageNetStd[0], kImageNetStd[1], kImageNetStd[2]});
  return ((hwc - mean) / std).permute({2, 0, 1}).contiguous();
}

torch::Tensor preprocess_batch(const std::vector<cv::Mat>& images, int size) {
  std::vector<torch::Tensor> tensors;
  tensors.reserve(images.size());
  for (const cv::Mat& image : images) tensors.push_back(preprocess_image(image, size));
  return stack_images(tensors);
}

torch::Tensor stack_images(const std::vector<torch::Tensor>& images) {
  STUN_CHECK(!images.empty(), "stack_images: no images");
  for (const torch::Tensor& t : images)
    STUN_CHECK_EQ(t.sizes(), images.front().sizes(), "stack_images: images of different sizes");
  STUN_CHECK_EQ(images.front().dim(), 3, "stack_images: every image must be [3, S, S]");
  STUN_CHECK_EQ(images.front().size(0), 3, "stack_images: every image must be [3, S, S]");
  return torch::stack(images).contiguous();
}

}  // namespace stun
