#pragma once
// A PlaceNet prepared for inference on oneDNN (MKL-DNN, built into
// LibTorch): each BatchNorm's running statistics and affine parameters are
// folded into the convolution before it (w' = w g / sqrt(v + eps),
// b' = beta - m g / sqrt(v + eps)); the folded weights are reordered once
// into oneDNN's blocked layout; the activations stay in that layout from
// the stem to the last layer, with ReLU and the residual additions in
// place. GeM and the heads then run on the ordinary tensor. In eval mode
// the outputs equal PlaceNet::forward's to float32 rounding (tested). It
// is faster than channels-last, most on the small net, whose many small
// layers pay for the BatchNorm passes and layout changes it removes
// (docs/benchmarks.md, bench_inference).
//
// The convolutions and BatchNorms are a snapshot of the weights; GeM's
// exponent and the heads are the net's own, read at each call. Rebuild
// after the net trains further.
//
// This header includes torch/torch.h: include it only from torch-heavy targets.

#include <string>
#include <vector>

#include "core/model/stun_net.h"

namespace stun {

class FoldedNet {
 public:
  // Whether `net` can be folded here: LibTorch has oneDNN, the net is on
  // the CPU in float32, and it has no MC Dropout (dropout between a
  // convolution and its BatchNorm does not fold).
  static bool supported(const PlaceNet& net);
  // Throws StunError when !supported(net). Reads the running statistics,
  // so the result is eval mode's network whatever net's mode.
  explicit FoldedNet(const PlaceNet& net);

  // images [B, 3, H, W] float32 on the CPU -> PlaceNet::forward's output in
  // eval mode.
  PlaceOutput forward(const torch::Tensor& images);

 private:
  struct Conv {
    torch::Tensor weight;  // oneDNN layout
    torch::Tensor bias;    // [C_out], ordinary
    std::vector<int64_t> stride, padding, dilation;
    int64_t groups = 1;
    torch::Tensor run(const torch::Tensor& x) const;
  };
  struct Block {
    std::vector<Conv> convs;  // 2 (BasicBlock) or 3 (Bottleneck), ReLU after all but the last
    bool has_downsample = false;
    Conv downsample;
  };

  static Conv fold(const torch::nn::Conv2dImpl& conv, const SyncedBatchNorm2dImpl& bn);

  PlaceNet net_;  // GeM and the heads run from the net itself
  Conv stem_;
  std::vector<int64_t> pool_kernel_, pool_stride_, pool_padding_;
  std::vector<Block> blocks_;
};

}  // namespace stun
