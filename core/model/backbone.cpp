#include "core/model/backbone.h"

#include <array>
#include <regex>
#include <utility>

#include "core/util/error.h"

namespace stun {

namespace nn = torch::nn;

std::string to_string(BackboneArch arch) {
  switch (arch) {
    case BackboneArch::kResNet50:
      return "resnet50";
    case BackboneArch::kResNet18:
      return "resnet18";
    case BackboneArch::kSmall:
      return "small";
  }
  STUN_CHECK(false, "unknown BackboneArch");
}

BackboneArch backbone_arch_from_string(const std::string& name) {
  for (BackboneArch a : {BackboneArch::kResNet50, BackboneArch::kResNet18, BackboneArch::kSmall})
    if (to_string(a) == name) return a;
  throw StunError("unknown backbone '" + name + "' (expected resnet50, resnet18 or small)");
}

namespace {

// What differs between the three trunks. Everything else is torchvision's
// ResNet: stem conv (no bias) + BN + ReLU + 3x3/2 max-pool, four layers.
struct TrunkSpec {
  bool bottleneck;
  std::array<int64_t, 4> blocks;
  std::array<int64_t, 4> planes;
  std::array<int64_t, 4> strides;
  int64_t stem_channels;
  int64_t stem_kernel;
};

TrunkSpec trunk_spec(BackboneArch arch) {
  switch (arch) {
    case BackboneArch::kResNet50:
      return {true, {3, 4, 6, 3}, {64, 128, 256, 512}, {1, 2, 2, 2}, 64, 7};
    case BackboneArch::kResNet18:
      return {false, {2, 2, 2, 2}, {64, 128, 256, 512}, {1, 2, 2, 2}, 64, 7};
    case BackboneArch::kSmall:
      // At 80 px: stem /2 -> 40, max-pool -> 20, layer2 -> 10, layer3 -> 5;
      // layer4 keeps 5x5 so GeM still pools over a spatial grid. About 1/40
      // of ResNet-18's multiply-adds at 224 px.
      return {false, {1, 1, 1, 1}, {32, 64, 128, 256}, {1, 2, 2, 1}, 32, 5};
  }
  STUN_CHECK(false, "unknown BackboneArch");
}

nn::Conv2d conv(int64_t in, int64_t out, int64_t kernel, int64_t stride) {
  return nn::Conv2d(
      nn::Conv2dOptions(in, out, kernel).stride(stride).padding(kernel / 2).bias(false));
}

nn::Sequential downsample_if_needed(int64_t in, int64_t out, int64_t stride) {
  if (stride == 1 && in == out) return nn::Sequential(nullptr);
  return nn::Sequential(conv(in, out, 1, stride), SyncedBatchNorm2d(out));
}

template <typename Block>
ResLayer make_layer(int64_t& in_planes, int64_t planes, int64_t blocks, int64_t stride,
                    double dropout_p) {
  ResLayer layer;
  for (int64_t i = 0; i < blocks; ++i) {
    layer->append(Block(in_planes, planes, i == 0 ? stride : 1, dropout_p));
    in_planes = planes * Block::ContainedType::kExpansion;
  }
  return layer;
}

void init_like_torchvision(nn::Module& module) {
  torch::NoGradGuard no_grad;
  for (auto& m : module.modules(/*include_self=*/true)) {
    if (auto* c = m->as<nn::Conv2d>()) {
      nn::init::kaiming_normal_(c->weight, 0.0, torch::kFanOut, torch::kReLU);
    } else if (auto* b = m->as<SyncedBatchNorm2d>()) {
      nn::init::ones_(b->weight);
      nn::init::zeros_(b->bias);
    }
  }
}

}  // namespace

int64_t embedding_dim(BackboneArch arch) {
  const TrunkSpec s = trunk_spec(arch);
  return s.planes[3] * (s.bottleneck ? BottleneckImpl::kExpansion : BasicBlockImpl::kExpansion);
}

GeMImpl::GeMImpl(double p_init, double eps_) : eps(eps_) {
  p = register_parameter("p", torch::full({1}, p_init));
}

torch::Tensor GeMImpl::forward(const torch::Tensor& x) {
  STUN_CHECK_EQ(x.dim(), 4, "GeM expects [B, C, H, W]");
  return x.clamp_min(eps).pow(p).mean({2, 3}).pow(p.reciprocal());
}

void ResLayerImpl::append(BasicBlock block) {
  register_module(std::to_string(children().size()), std::move(block));
}

void ResLayerImpl::append(Bottleneck block) {
  register_module(std::to_string(children().size()), std::move(block));
}

torch::Tensor ResLayerImpl::forward(torch::Tensor x) {
  for (const auto& child : children()) {
    if (auto* basic = child->as<BasicBlock>()) {
      x = basic->forward(x);
    } else {
      auto* bottleneck = child->as<Bottleneck>();
      STUN_CHECK(bottleneck, "ResLayer holds a module that is not a residual block");
      x = bottleneck->forward(x);
    }
  }
  return x;
}

torch::Tensor downsample_forward(nn::Sequential& downsample, const torch::Tensor& x,
                                 double dropout_p) {
  if (dropout_p <= 0) return downsample->forward(x);
  auto* c = downsample[0]->as<nn::Conv2d>();
  auto* b = downsample[1]->as<SyncedBatchNorm2d>();
  STUN_CHECK(c && b, "downsample is not (conv, batchnorm)");
  return b->forward(torch::dropout(c->forward(x), dropout_p, /*train=*/true));
}

BasicBlockImpl::BasicBlockImpl(int64_t in_planes, int64_t planes, int64_t stride, double p)
    : dropout_p(p) {
  conv1 = register_module("conv1", conv(in_planes, planes, 3, stride));
  bn1 = register_module("bn1", SyncedBatchNorm2d(planes));
  relu = register_module("relu", nn::ReLU(nn::ReLUOptions(true)));
  conv2 = register_module("conv2", conv(planes, planes, 3, 1));
  bn2 = register_module("bn2", SyncedBatchNorm2d(planes));
  downsample = downsample_if_needed(in_planes, planes * kExpansion, stride);
  if (downsample) register_module("downsample", downsample);
}

torch::Tensor BasicBlockImpl::forward(const torch::Tensor& x) {
  if (dropout_p > 0) {
    auto drop = [&](const torch::Tensor& t) { return torch::dropout(t, dropout_p, true); };
    torch::Tensor out = relu(bn1(drop(conv1(x))));
    out = bn2(drop(conv2(out)));
    out += downsample ? downsample_forward(downsample, x, dropout_p) : x;
    return relu(out);
  }
  torch::Tensor out = relu(bn1(conv1(x)));
  out = bn2(conv2(out));
  out += downsample ? downsample->forward(x) : x;
  return relu(out);
}

BottleneckImpl::BottleneckImpl(int64_t in_planes, int64_t planes, int64_t stride, double p)
    : dropout_p(p) {
  conv1 = register_module("conv1", conv(in_planes, planes, 1, 1));
  bn1 = register_module("bn1", SyncedBatchNorm2d(planes));
  conv2 = register_module("conv2", conv(planes, planes, 3, stride));
  bn2 = register_module("bn2", SyncedBatchNorm2d(planes));
  conv3 = register_module("conv3", conv(planes, planes * kExpansion, 1, 1));
  bn3 = register_module("bn3", SyncedBatchNorm2d(planes * kExpansion));
  relu = register_module("relu", nn::ReLU(nn::ReLUOptions(true)));
  downsample = downsample_if_needed(in_planes, planes * kExpansion, stride);
  if (downsample) register_module("downsample", downsample);
}

torch::Tensor BottleneckImpl::forward(const torch::Tensor& x) {
  if (dropout_p > 0) {
    auto drop = [&](const torch::Tensor& t) { return torch::dropout(t, dropout_p, true); };
    torch::Tensor out = relu(bn1(drop(conv1(x))));
    out = relu(bn2(drop(conv2(out))));
    out = bn3(drop(conv3(out)));
    out += downsample ? downsample_forward(downsample, x, dropout_p) : x;
    return relu(out);
  }
  torch::Tensor out = relu(bn1(conv1(x)));
  out = relu(bn2(conv2(out)));
  out = bn3(conv3(out));
  out += downsample ? downsample->forward(x) : x;
  return relu(out);
}

nn::Sequential make_backbone(const BackboneOptions& options) {
  const TrunkSpec s = trunk_spec(options.arch);
  nn::Sequential trunk;
  trunk->push_back(conv(3, s.stem_channels, s.stem_kernel, 2));                   // 0 conv1
  trunk->push_back(SyncedBatchNorm2d(s.stem_channels));                           // 1 bn1
  trunk->push_back(nn::ReLU(nn::ReLUOptions(true)));                              // 2 relu
  trunk->push_back(nn::MaxPool2d(nn::MaxPool2dOptions(3).stride(2).padding(1)));  // 3 maxpool
  int64_t in_planes = s.stem_channels;
  for (int i = 0; i < 4; ++i) {  // 4..7 layer1..layer4
    trunk->push_back(s.bottleneck ? make_layer<Bottleneck>(in_planes, s.planes[i], s.blocks[i],
                                                           s.strides[i], options.dropout_p)
                                  : make_layer<BasicBlock>(in_planes, s.planes[i], s.blocks[i],
                                                           s.strides[i], options.dropout_p));
  }
  trunk->push_back(GeM(options.gem_p, options.gem_eps));  // 8 GeM (flattens)
  init_like_torchvision(*trunk);
  if (options.freeze_bn_affine) freeze_batchnorm_affine(*trunk);
  return trunk;
}

void freeze_batchnorm_affine(nn::Module& module) {
  for (auto& m : module.modules(/*include_self=*/true)) {
    if (auto* b = m->as<SyncedBatchNorm2d>()) {
      if (b->weight.defined()) b->weight.set_requires_grad(false);
      if (b->bias.defined()) b->bias.set_requires_grad(false);
    }
  }
}

void use_channels_last(nn::Module& module) {
  torch::NoGradGuard no_grad;
  for (auto& p : module.parameters())
    if (p.dim() == 4) p.set_data(p.contiguous(at::MemoryFormat::ChannelsLast));
}

std::vector<torch::Tensor> trainable_parameters(const nn::Module& module) {
  std::vector<torch::Tensor> out;
  for (const auto& p : module.parameters())
    if (p.requires_grad()) out.push_back(p);
  return out;
}

std::vector<std::string> state_names(const nn::Module& module) {
  std::vector<std::string> names;
  for (const auto& kv : module.named_parameters()) names.push_back(kv.key());
  for (const auto& kv : module.named_buffers()) names.push_back(kv.key());
  return names;
}

namespace {
const char* const kTorchvisionTop[] = {"conv1",  "bn1",    nullptr,  nullptr,
                                       "layer1", "layer2", "layer3", "layer4"};
}

std::optional<std::string> stun_name_from_torchvision(const std::string& key) {
  const auto dot = key.find('.');
  if (dot == std::string::npos || dot + 1 == key.size()) return std::nullopt;
  const std::string head = key.substr(0, dot);
  for (int i = 0; i < 8; ++i) {
    if (kTorchvisionTop[i] && head == kTorchvisionTop[i])
      return "backbone." + std::to_string(i) + key.substr(dot);
  }
  return std::nullopt;
}

std::optional<std::string> torchvision_name_from_stun(const std::string& name) {
  static const std::regex re(R"(backbone\.([0-7])(\..+))");
  std::smatch m;
  if (!std::regex_match(name, m, re)) return std::nullopt;
  const char* head = kTorchvisionTop[m[1].str()[0] - '0'];
  if (!head) return std::nullopt;
  return std::string(head) + m[2].str();
}

}  // namespace stun
