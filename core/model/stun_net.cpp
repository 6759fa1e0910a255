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
  backbone = register_module("backbone", make_backbone(b));
  if (options.has_variance) {
    const int64_t d = dim();
    var_head = nn::Sequential(nn::Linear(d, d));
    if (options.variance_activation == VarianceActivation::kSigmoid)
      var_head->push_back(nn::Sigmoid());
    else
      var_head->push_back(nn::Identity());
    register_module("var_head", var_head);
  }
}

torch::Tensor PlaceNetImpl::features(const torch::Tensor& images) {
  STUN_CHECK(images.dim() == 4 && images.size(1) == 3, "PlaceNet expects images [B, 3, H, W]");
  return backbone->forward(images);
}

PlaceOutput PlaceNetImpl::forward(const torch::Tensor& images) {
  const torch::Tensor f = features(images);
  PlaceOutput out;
  // F.normalize(f, p=2, dim=1) as in PyTorch: f / max(||f||, 1e-12).
  out.mu = nn::functional::normalize(f, nn::functional::NormalizeFuncOptions().p(2).dim(1));
  if (var_head) out.s = var_head->forward(f);
  return out;
}

}  // namespace stun
