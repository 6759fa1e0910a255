#include "core/model/stun_net.h"

#include "core/util/error.h"

namespace stun {

namespace nn = torch::nn;

PlaceNetImpl::PlaceNetImpl(const PlaceNetOptions& options) : options_(options) {
  BackboneOptions b;
  b.arch = options.arch;
  b.freeze_bn_affine = options.freeze_bn_affine;
  b.gem_p = options.gem_p;
  b.gem_eps = options.gem_eps;
  b.dropout_p = options.dropout_p;
  backbone = register_module("backbone", make_backbone(b));
  if (options.has_variance) {
    STUN_CHECK_GE(options.variance_dim, 0, "PlaceNet: variance_dim out of range");
    STUN_CHECK_LE(options.variance_dim, dim(), "PlaceNet: variance_dim out of range");
    var_head = nn::Sequential(nn::Linear(dim(), sigma_dim()));
    switch (options.variance_activation) {
      case VarianceActivation::kSigmoid:
        var_head->push_back(nn::Sigmoid());
        break;
      case VarianceActivation::kIdentity:
        var_head->push_back(nn::Identity());
        break;
      case VarianceActivation::kSoftplus:
        var_head->push_back(nn::Softplus());
        break;
    }
    register_module("var_head", var_head);
  }
}

int64_t PlaceNetImpl::sigma_dim() const {
  if (!options_.has_variance) return 0;
  return options_.variance_dim > 0 ? options_.variance_dim : dim();
}

torch::Tensor PlaceNetImpl::features(const torch::Tensor& images) {
  STUN_CHECK_EQ(images.dim(), 4, "PlaceNet expects images [B, 3, H, W]");
  STUN_CHECK_EQ(images.size(1), 3, "PlaceNet expects images [B, 3, H, W]");
  if (options_.dropout_p <= 0) return backbone->forward(images);
  // MC Dropout: the stem convolution (child 0) is followed by dropout too;
  // the blocks apply their own after each of their convolutions.
  torch::Tensor x = images;
  size_t i = 0;
  for (auto& child : *backbone) {
    x = child.forward<torch::Tensor>(x);
    if (i++ == 0) x = torch::dropout(x, options_.dropout_p, /*train=*/true);
  }
  return x;
}

PlaceOutput PlaceNetImpl::forward(const torch::Tensor& images) { return heads(features(images)); }

PlaceOutput PlaceNetImpl::heads(const torch::Tensor& f) {
  PlaceOutput out;
  // F.normalize(f, p=2, dim=1) as in PyTorch: f / max(||f||, 1e-12).
  out.mu = nn::functional::normalize(f, nn::functional::NormalizeFuncOptions().p(2).dim(1));
  if (var_head) {
    out.s = var_head->forward(f);
    if (options_.variance_activation == VarianceActivation::kSoftplus) out.s = out.s + 1e-6;
  }
  return out;
}

}  // namespace stun
