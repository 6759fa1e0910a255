#pragma once
// Image preprocessing for the networks, explicit and tested: BGR (OpenCV) ->
// RGB, resize to S x S, scale to [0, 1], ImageNet normalisation, CHW, as an
// owned contiguous float tensor.
//
// Resizing: cv::INTER_AREA when both sides shrink (or stay), INTER_LINEAR
// when either grows. (torchvision's Resize on PIL images antialiases as well,
// so pixel-exact parity with Python needs images already at S x S.)
//
// This header includes torch/torch.h: include it only from torch-heavy targets.

#include <torch/torch.h>
#include <opencv2/core.hpp>

#include <vector>

namespace stun {

// ImageNet statistics (RGB order) used by torchvision's pretrained models.
inline constexpr float kImageNetMean[3] = {0.485f, 0.456f, 0.406f};
inline constexpr float kImageNetStd[3] = {0.229f, 0.224f, 0.225f};

// image: CV_8UC3 BGR (also accepted: CV_8UC1 grey, CV_8UC4 BGRA), non-empty.
// Returns float32 [3, size, size], RGB, (x / 255 - mean) / std, contiguous,
// owning its memory. Throws StunError for an empty image or another type.
torch::Tensor preprocess_image(const cv::Mat& image, int size);

// The two halves of preprocess_image, for callers that keep the first
// (core/train/image_cache.h): the image as 8-bit RGB at size x size
// (CV_8UC3; same checks and errors), and that image normalised into the
// network's float32 [3, S, S]. normalised_tensor(rgb_at_input_size(i, s))
// equals preprocess_image(i, s) exactly.
cv::Mat rgb_at_input_size(const cv::Mat& image, int size);
torch::Tensor normalised_tensor(const cv::Mat& rgb);

// Preprocesses each image and stacks them: [B, 3, size, size].
torch::Tensor preprocess_batch(const std::vector<cv::Mat>& images, int size);

// Stacks already preprocessed [3, S, S] tensors into [B, 3, S, S]; all must
// have the same shape.
torch::Tensor stack_images(const std::vector<torch::Tensor>& images);

}  // namespace stun
