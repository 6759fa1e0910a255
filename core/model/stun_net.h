#pragma once
// The STUN networks: a teacher (backbone + GeM + L2 mean head -> mu) and a
// student (the same plus a variance head in parallel -> s), one module.
//
// State names equal the released STUN checkpoint's: backbone.0.* ..
// backbone.8.p (see backbone.h) and, for the student, var_head.0.weight /
// var_head.0.bias (var_head is a Sequential: 0 = Linear(D, D), 1 = activation).
//
// This header includes torch/torch.h: include it only from torch-heavy targets.

#include <torch/torch.h>

#include "core/model/backbone.h"

namespace stun {

// What follows the variance head's Linear layer.
enum class VarianceActivation {
  kSigmoid,   // docs/method.md "Heads" and the released code: s = sigmoid(W f + b)
  kIdentity,  // unconstrained log sigma^2, for the paper's gaussian-nll form
  kSoftplus,  // the head output IS sigma^2: softplus(W f + b) + 1e-6 (PFE, BTL)
};

struct PlaceNetOptions {
  BackboneArch arch = BackboneArch::kResNet50;
  bool has_variance = false;  // false: teacher; true: student
  VarianceActivation variance_activation = VarianceActivation::kSigmoid;
  // Columns of the variance head: 0 means D (STUN, PFE); 1 is BTL's
  // isotropic variance.
  int64_t variance_dim = 0;
  // MC Dropout: element dropout with this probability after every
  // convolution (stem, blocks, downsample), active in training AND in eval
  // mode (docs/method.md "MC Dropout"). Functional, so the state names stay
  // unchanged.
  double dropout_p = 0;
  bool freeze_bn_affine = true;
  double gem_p = 3.0;
  double gem_eps = 1e-6;
};

struct PlaceOutput {
  torch::Tensor mu;  // [B, D], unit L2 norm per row
  torch::Tensor s;   // [B, Ds] variance-head output; undefined for a teacher
};

class PlaceNetImpl : public torch::nn::Module {
 public:
  explicit PlaceNetImpl(const PlaceNetOptions& options = {});

  // images: [B, 3, H, W] float, ImageNet-normalised RGB (preprocess.h).
  PlaceOutput forward(const torch::Tensor& images);
  // The pooled, unnormalised GeM feature [B, D] that both heads read.
  torch::Tensor features(const torch::Tensor& images);
  // The heads on that feature: forward(images) is heads(features(images)).
  PlaceOutput heads(const torch::Tensor& features);

  const PlaceNetOptions& options() const { return options_; }
  bool has_variance() const { return options_.has_variance; }
  int64_t dim() const { return embedding_dim(options_.arch); }
  // Ds: columns of the variance head (0 for a teacher).
  int64_t sigma_dim() const;

  torch::nn::Sequential backbone{nullptr};
  torch::nn::Sequential var_head{nullptr};  // null for a teacher

 private:
  PlaceNetOptions options_;
};
TORCH_MODULE(PlaceNet);

}  // namespace stun
