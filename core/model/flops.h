#pragma once
// What a network costs per image, counted from its layers' shapes: the
// arithmetic the benchmarks divide their time by (docs/benchmarks.md).
//
// The convention is the usual one (torchvision's and fvcore's tables count
// the same way): the multiply-adds of every convolution and linear layer, 2
// FLOP each. BatchNorm, ReLU, pooling, GeM, the residual additions and the
// losses are not counted; in ResNet-50 they are under 1% of the
// multiply-adds.
//
// A training step's backward pass costs, per layer, one more product the
// size of the forward's for the weight gradient (when the weight is
// trained) and one for the input gradient (when anything before the layer
// is trained, so that the gradient has somewhere to go). The first
// convolution's input gradient is therefore never computed, and a frozen
// backbone under a trained head costs only the head's.
//
// This header includes torch/torch.h: include it only from torch-heavy targets.

#include <string>
#include <vector>

#include "core/model/stun_net.h"

namespace stun {

struct LayerCost {
  std::string name;             // state-name prefix, e.g. "backbone.4.0.conv2"
  double forward = 0;           // FLOP per image
  double weight_grad = 0;       // FLOP per image, 0 when the weight is frozen
  double input_grad = 0;        // FLOP per image, 0 when nothing upstream is trained
  std::vector<int64_t> output;  // [C, H, W] of a convolution, [features] of a linear layer
};

struct NetworkCost {
  std::vector<LayerCost> layers;  // in the order the forward pass runs them
  double forward = 0;             // FLOP per image
  double backward = 0;            // FLOP per image, as the parameters' requires_grad stand
  double training() const { return forward + backward; }
};

// Walks `net` (the backbone's stem, layers and GeM, then the variance head)
// for one image of height x width. Throws StunError when an image that small
// leaves no pixels after some layer.
NetworkCost network_cost(const PlaceNet& net, int64_t height, int64_t width);

}  // namespace stun
