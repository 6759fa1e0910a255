#include "core/model/folded_net.h"

#include <ATen/Context.h>

#include <utility>

#include "core/util/error.h"

namespace stun {

namespace nn = torch::nn;

namespace {

std::vector<int64_t> pair_of(const torch::ExpandingArray<2>& a) { return {(*a)[0], (*a)[1]}; }

}  // namespace

bool FoldedNet::supported(const PlaceNet& net) {
  if (!at::hasMKLDNN() || !net || net->options().dropout_p > 0) return false;
  for (const auto& p : net->parameters())
    if (!p.device().is_cpu() || p.scalar_type() != torch::kFloat32) return false;
  return true;
}

FoldedNet::Conv FoldedNet::fold(const nn::Conv2dImpl& conv, const SyncedBatchNorm2dImpl& bn) {
  const auto& o = conv.options;
  const auto* padding = c10::get_if<torch::ExpandingArray<2>>(&o.padding());
  STUN_CHECK(padding, "FoldedNet: only explicit convolution padding folds");
  // In double, then rounded once to float32.
  const torch::Tensor var = bn.running_var.to(torch::kFloat64);
  const torch::Tensor mean = bn.running_mean.to(torch::kFloat64);
  torch::Tensor scale = (var + bn.eps).rsqrt();
  torch::Tensor shift = -mean * scale;
  if (bn.weight.defined()) {
    scale = scale * bn.weight.to(torch::kFloat64);
    shift = shift * bn.weight.to(torch::kFloat64);
  }
  if (bn.bias.defined()) shift = shift + bn.bias.to(torch::kFloat64);
  if (conv.bias.defined()) shift = shift + conv.bias.to(torch::kFloat64) * scale;
  Conv c;
  c.stride = pair_of(o.stride());
  c.padding = pair_of(*padding);
  c.dilation = pair_of(o.dilation());
  c.groups = o.groups();
  const torch::Tensor w = (conv.weight.to(torch::kFloat64) * scale.view({-1, 1, 1, 1}))
                              .to(torch::kFloat32)
                              .contiguous();
  c.weight =
      at::mkldnn_reorder_conv2d_weight(w.to_mkldnn(), c.padding, c.stride, c.dilation, c.groups);
  c.bias = shift.to(torch::kFloat32).contiguous();
  return c;
}

torch::Tensor FoldedNet::Conv::run(const torch::Tensor& x) const {
  return at::mkldnn_convolution(x, weight, bias, padding, stride, dilation, groups);
}

FoldedNet::FoldedNet(const PlaceNet& net) : net_(net) {
  if (!supported(net))
    throw StunError(
        "FoldedNet: this net cannot be folded (no oneDNN in LibTorch, MC Dropout, or not float32 "
        "on the CPU)");
  torch::NoGradGuard no_grad;
  const auto& trunk = *net->backbone;
  const auto* stem = trunk.ptr(0)->as<nn::Conv2d>();
  const auto* stem_bn = trunk.ptr(1)->as<SyncedBatchNorm2d>();
  const auto* pool = trunk.ptr(3)->as<nn::MaxPool2d>();
  STUN_CHECK(stem && stem_bn && trunk.ptr(2)->as<nn::ReLU>() && pool,
             "FoldedNet: the trunk does not start conv, BatchNorm, ReLU, max-pool");
  stem_ = fold(*stem, *stem_bn);
  pool_kernel_ = pair_of(pool->options.kernel_size());
  pool_stride_ = pair_of(pool->options.stride());
  pool_padding_ = pair_of(pool->options.padding());
  STUN_CHECK(pair_of(pool->options.dilation()) == std::vector<int64_t>({1, 1}) &&
                 !pool->options.ceil_mode(),
             "FoldedNet: the max-pool has dilation or ceil mode");
  for (size_t i = 4; i < 8; ++i) {
    auto* layer = trunk.ptr(i)->as<ResLayer>();
    STUN_CHECK(layer, "FoldedNet: backbone." + std::to_string(i) + " is not a residual layer");
    for (const auto& child : layer->children()) {
      Block b;
      if (auto* basic = child->as<BasicBlock>()) {
        b.convs = {fold(*basic->conv1, *basic->bn1), fold(*basic->conv2, *basic->bn2)};
        if (basic->downsample) {
          b.has_downsample = true;
          b.downsample = fold(*basic->downsample[0]->as<nn::Conv2d>(),
                              *basic->downsample[1]->as<SyncedBatchNorm2d>());
        }
      } else {
        auto* bottleneck = child->as<Bottleneck>();
        STUN_CHECK(bottleneck, "FoldedNet: a residual layer holds a module that is not a block");
        b.convs = {fold(*bottleneck->conv1, *bottleneck->bn1),
                   fold(*bottleneck->conv2, *bottleneck->bn2),
                   fold(*bottleneck->conv3, *bottleneck->bn3)};
        if (bottleneck->downsample) {
          b.has_downsample = true;
          b.downsample = fold(*bottleneck->downsample[0]->as<nn::Conv2d>(),
                              *bottleneck->downsample[1]->as<SyncedBatchNorm2d>());
        }
      }
      blocks_.push_back(std::move(b));
    }
  }
  STUN_CHECK(trunk.ptr(8)->as<GeM>(), "FoldedNet: backbone.8 is not GeM");
}

PlaceOutput FoldedNet::forward(const torch::Tensor& images) {
  STUN_CHECK(images.dim() == 4 && images.size(1) == 3, "FoldedNet expects images [B, 3, H, W]");
  STUN_CHECK(images.device().is_cpu() && images.scalar_type() == torch::kFloat32,
             "FoldedNet expects float32 images on the CPU");
  torch::NoGradGuard no_grad;
  torch::Tensor x = images.contiguous().to_mkldnn();
  x = stem_.run(x).relu_();
  x = at::max_pool2d(x, pool_kernel_, pool_stride_, pool_padding_);
  for (const Block& b : blocks_) {
    torch::Tensor out = x;
    for (size_t i = 0; i < b.convs.size(); ++i) {
      out = b.convs[i].run(out);
      if (i + 1 < b.convs.size()) out.relu_();
    }
    out.add_(b.has_downsample ? b.downsample.run(x) : x);
    x = out.relu_();
  }
  const torch::Tensor dense = x.to_dense();
  return net_->heads(net_->backbone[8]->as<GeM>()->forward(dense));
}

}  // namespace stun
