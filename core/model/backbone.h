#pragma once
// Convolutional backbones with torchvision's module structure, and GeM pooling.
//
// Naming scheme: make_backbone() returns the trunk exactly as STUN builds it,
// nn.Sequential(*list(resnet.children())[:-2], GeM()), so that inside a
// PlaceNet (registered as "backbone") the state names ARE the released STUN
// checkpoint's:
//   backbone.0.*  conv1          backbone.4.*  layer1   (e.g. backbone.4.0.conv1.weight,
//   backbone.1.*  bn1            backbone.5.*  layer2         backbone.4.0.downsample.0.weight)
//   backbone.2    relu           backbone.6.*  layer3
//   backbone.3    maxpool        backbone.7.*  layer4
//   backbone.8.p  GeM exponent
// Within a layer, blocks are numbered 0.. and hold torchvision's names
// (conv1, bn1, conv2, bn2, [conv3, bn3,] relu, downsample.0 conv, downsample.1 bn).
// stun_name_from_torchvision() maps a torchvision resnet key onto this scheme.
//
// This header includes torch/torch.h: include it only from torch-heavy targets.

#include <torch/torch.h>

#include <optional>
#include <string>
#include <vector>

#include "core/model/batch_norm.h"

namespace stun {

enum class BackboneArch {
  kResNet50,  // torchvision resnet50 trunk, D = 2048 (the paper's)
  kResNet18,  // torchvision resnet18 trunk, D = 512
  kSmall,     // a small ResNet-18-shaped net for CPU training at 64-96 px, D = 256
};

// "resnet50", "resnet18", "small".
std::string to_string(BackboneArch arch);
// Inverse of to_string; throws StunError naming the accepted values.
BackboneArch backbone_arch_from_string(const std::string& name);
// Embedding dimension D (channels of the last layer).
int64_t embedding_dim(BackboneArch arch);

// Generalised-mean pooling: (mean over HxW of clamp(x, eps)^p)^(1/p), flattened.
// [B, C, H, W] -> [B, C]. p is a learnable parameter of shape [1] named "p".
class GeMImpl : public torch::nn::Module {
 public:
  explicit GeMImpl(double p = 3.0, double eps = 1e-6);
  torch::Tensor forward(const torch::Tensor& x);

  torch::Tensor p;
  double eps;
};
TORCH_MODULE(GeM);

// torchvision's BasicBlock (two 3x3 convs; expansion 1).
class BasicBlockImpl : public torch::nn::Module {
 public:
  // dropout_p > 0: dropout after every convolution, in training and eval (MC Dropout).
  BasicBlockImpl(int64_t in_planes, int64_t planes, int64_t stride, double dropout_p = 0);
  torch::Tensor forward(const torch::Tensor& x);

  static constexpr int64_t kExpansion = 1;
  torch::nn::Conv2d conv1{nullptr}, conv2{nullptr};
  SyncedBatchNorm2d bn1{nullptr}, bn2{nullptr};
  torch::nn::ReLU relu{nullptr};
  torch::nn::Sequential downsample{nullptr};  // registered only when needed, as torchvision
  double dropout_p = 0;
};
TORCH_MODULE(BasicBlock);

// torchvision's Bottleneck (ResNet v1.5: stride on the 3x3 conv; expansion 4).
class BottleneckImpl : public torch::nn::Module {
 public:
  BottleneckImpl(int64_t in_planes, int64_t planes, int64_t stride, double dropout_p = 0);
  torch::Tensor forward(const torch::Tensor& x);

  static constexpr int64_t kExpansion = 4;
  torch::nn::Conv2d conv1{nullptr}, conv2{nullptr}, conv3{nullptr};
  SyncedBatchNorm2d bn1{nullptr}, bn2{nullptr}, bn3{nullptr};
  torch::nn::ReLU relu{nullptr};
  torch::nn::Sequential downsample{nullptr};
  double dropout_p = 0;
};
TORCH_MODULE(Bottleneck);

// The downsample branch of a block with dropout after its convolution.
torch::Tensor downsample_forward(torch::nn::Sequential& downsample, const torch::Tensor& x,
                                 double dropout_p);

// One ResNet layer: BasicBlocks or Bottlenecks registered as "0", "1", ... and
// applied in that order. (LibTorch's Sequential cannot hold a Sequential.)
class ResLayerImpl : public torch::nn::Module {
 public:
  void append(BasicBlock block);
  void append(Bottleneck block);
  torch::Tensor forward(torch::Tensor x);
};
TORCH_MODULE(ResLayer);

struct BackboneOptions {
  BackboneArch arch = BackboneArch::kResNet50;
  bool freeze_bn_affine = true;  // docs/method.md "Backbones": BatchNorm affine is frozen
  double gem_p = 3.0;
  double gem_eps = 1e-6;
  double dropout_p = 0;  // MC Dropout inside the blocks (see PlaceNetOptions::dropout_p)
};

// The trunk plus GeM as a Sequential with children 0..8 (see the naming
// scheme above). Input [B, 3, H, W] (ImageNet-normalised RGB), output [B, D].
// Convolutions get torchvision's initialisation (Kaiming normal, fan_out),
// BatchNorm weight 1 and bias 0.
torch::nn::Sequential make_backbone(const BackboneOptions& options);

// Sets requires_grad(false) on the weight and bias of every BatchNorm in
// `module` (running statistics still follow train()/eval() as in PyTorch).
// Call again after replacing parameters wholesale.
void freeze_batchnorm_affine(torch::nn::Module& module);

// Stores every 4-D parameter of `module` (the convolution weights) in
// channels-last (NHWC) memory, in place, keeping its values and
// requires_grad. A convolution whose weight is channels-last computes, and
// returns, channels-last whatever its input's layout, so the whole trunk
// then runs in NHWC: oneDNN's convolutions, forward and backward, are
// markedly faster so on this CPU (docs/benchmarks.md). Call before an
// optimiser takes the parameters, so its state follows the layout.
void use_channels_last(torch::nn::Module& module);

// Parameters that an optimiser should update (requires_grad true).
std::vector<torch::Tensor> trainable_parameters(const torch::nn::Module& module);

// Every state name of `module` — parameters first, then buffers, each in
// registration order — i.e. the keys a state_dict of it has.
std::vector<std::string> state_names(const torch::nn::Module& module);

// Maps a torchvision resnet state_dict key onto this module scheme, prefixed
// "backbone.": "conv1.weight" -> "backbone.0.weight", "bn1.running_mean" ->
// "backbone.1.running_mean", "layer1.0.conv1.weight" -> "backbone.4.0.conv1.weight",
// "layer4.2.downsample.1.bias" -> "backbone.7.2.downsample.1.bias".
// Returns nullopt for keys with no counterpart ("fc.weight", "fc.bias", anything else).
std::optional<std::string> stun_name_from_torchvision(const std::string& key);

// The inverse for backbone.0-7 ("backbone.4.0.conv1.weight" -> "layer1.0.conv1.weight");
// nullopt for anything else (backbone.8.p, var_head.*).
std::optional<std::string> torchvision_name_from_stun(const std::string& name);

}  // namespace stun
