#include "core/model/flops.h"

#include <type_traits>
#include <utility>

#include "core/util/error.h"

namespace stun {

namespace nn = torch::nn;

namespace {

// The walk's state: the activation's shape and whether a gradient flows
// into it (some parameter before it is trained).
struct Flow {
  int64_t c = 0, h = 0, w = 0;
  bool trained_upstream = false;
};

int64_t out_extent(int64_t in, int64_t kernel, int64_t stride, int64_t padding, int64_t dilation,
                   const std::string& layer) {
  const int64_t out = (in + 2 * padding - dilation * (kernel - 1) - 1) / stride + 1;
  if (out < 1)
    throw StunError("the input is too small for this network: no pixels are left after " + layer);
  return out;
}

class Walker {
 public:
  explicit Walker(NetworkCost& cost) : cost_(cost) {}

  Flow conv(const nn::Conv2dImpl& c, const std::string& name, Flow in) {
    const auto& o = c.options;
    STUN_CHECK_EQ(o.in_channels(), in.c, "network_cost: channel count mismatch at " + name);
    Flow out = in;
    out.c = o.out_channels();
    out.h = out_extent(in.h, (*o.kernel_size())[0], (*o.stride())[0], padding(o, 0),
                       (*o.dilation())[0], name);
    out.w = out_extent(in.w, (*o.kernel_size())[1], (*o.stride())[1], padding(o, 1),
                       (*o.dilation())[1], name);
    const double macs = double(out.c) * (double(in.c) / double(o.groups())) *
                        double((*o.kernel_size())[0]) * double((*o.kernel_size())[1]) *
                        double(out.h) * double(out.w);
    const bool trained = c.weight.requires_grad();
    add(name, 2 * macs, trained, in.trained_upstream, {out.c, out.h, out.w});
    out.trained_upstream = in.trained_upstream || trained || bias_trained(c.bias);
    return out;
  }

  Flow linear(const nn::LinearImpl& l, const std::string& name, Flow in) {
    const int64_t features = in.c * in.h * in.w;
    STUN_CHECK_EQ(l.options.in_features(), features,
                  "network_cost: feature count mismatch at " + name);
    const double macs = double(l.options.in_features()) * double(l.options.out_features());
    const bool trained = l.weight.requires_grad();
    add(name, 2 * macs, trained, in.trained_upstream, {l.options.out_features()});
    Flow out;
    out.c = l.options.out_features();
    out.h = out.w = 1;
    out.trained_upstream = in.trained_upstream || trained || bias_trained(l.bias);
    return out;
  }

  static Flow max_pool(const nn::MaxPool2dImpl& p, const std::string& name, Flow in) {
    const auto& o = p.options;
    Flow out = in;
    out.h = out_extent(in.h, (*o.kernel_size())[0], (*o.stride())[0], (*o.padding())[0],
                       (*o.dilation())[0], name);
    out.w = out_extent(in.w, (*o.kernel_size())[1], (*o.stride())[1], (*o.padding())[1],
                       (*o.dilation())[1], name);
    return out;
  }

  Flow batch_norm(const SyncedBatchNorm2dImpl& b, Flow in) {
    if (b.weight.defined() && b.weight.requires_grad()) in.trained_upstream = true;
    if (b.bias.defined() && b.bias.requires_grad()) in.trained_upstream = true;
    return in;
  }

  Flow downsample(nn::Sequential& d, const std::string& name, Flow in) {
    Flow f = conv(*d[0]->as<nn::Conv2d>(), name + ".0", in);
    return batch_norm(*d[1]->as<SyncedBatchNorm2d>(), f);
  }

  template <typename Block>
  Flow block(Block& b, const std::string& name, Flow in) {
    Flow f = batch_norm(*b.bn1, conv(*b.conv1, name + ".conv1", in));
    f = batch_norm(*b.bn2, conv(*b.conv2, name + ".conv2", f));
    if constexpr (std::is_same_v<Block, BottleneckImpl>)
      f = batch_norm(*b.bn3, conv(*b.conv3, name + ".conv3", f));
    Flow shortcut = b.downsample ? downsample(b.downsample, name + ".downsample", in) : in;
    STUN_CHECK(shortcut.c == f.c && shortcut.h == f.h && shortcut.w == f.w,
               "network_cost: the residual branches of " + name + " differ in shape");
    f.trained_upstream = f.trained_upstream || shortcut.trained_upstream;
    return f;
  }

 private:
  template <typename Options>
  static int64_t padding(const Options& o, int i) {
    const auto* p = c10::get_if<torch::ExpandingArray<2>>(&o.padding());
    STUN_CHECK(p, "network_cost: only explicit convolution padding is supported");
    return (**p)[size_t(i)];
  }

  static bool bias_trained(const torch::Tensor& bias) {
    return bias.defined() && bias.requires_grad();
  }

  void add(const std::string& name, double forward, bool weight_trained, bool upstream,
           std::vector<int64_t> output) {
    LayerCost l;
    l.name = name;
    l.forward = forward;
    l.weight_grad = weight_trained ? forward : 0;
    l.input_grad = upstream ? forward : 0;
    l.output = std::move(output);
    cost_.forward += l.forward;
    cost_.backward += l.weight_grad + l.input_grad;
    cost_.layers.push_back(std::move(l));
  }

  NetworkCost& cost_;
};

}  // namespace

NetworkCost network_cost(const PlaceNet& net, int64_t height, int64_t width) {
  STUN_CHECK(height > 0 && width > 0, "network_cost: the image has no pixels");
  NetworkCost cost;
  Walker walk(cost);
  Flow f{3, height, width, false};
  const auto children = net->backbone->named_children();
  for (const auto& item : children) {
    const std::string name = "backbone." + item.key();
    nn::Module& m = *item.value();
    if (auto* c = m.as<nn::Conv2d>()) {
      f = walk.conv(*c, name, f);
    } else if (auto* b = m.as<SyncedBatchNorm2d>()) {
      f = walk.batch_norm(*b, f);
    } else if (auto* p = m.as<nn::MaxPool2d>()) {
      f = Walker::max_pool(*p, name, f);
    } else if (m.as<ResLayer>()) {
      for (const auto& block : m.named_children()) {
        const std::string bname = name + "." + block.key();
        if (auto* basic = block.value()->as<BasicBlock>())
          f = walk.block(*basic, bname, f);
        else if (auto* bottleneck = block.value()->as<Bottleneck>())
          f = walk.block(*bottleneck, bname, f);
        else
          STUN_CHECK(false, "network_cost: " + bname + " is not a residual block");
      }
    } else if (auto* gem = m.as<GeM>()) {
      // Pools H x W away; its exponent is a parameter that may be trained.
      f.h = f.w = 1;
      if (gem->p.requires_grad()) f.trained_upstream = true;
    } else {
      STUN_CHECK(m.as<nn::ReLU>(), "network_cost: no cost model for " + name);
    }
  }
  if (net->var_head) walk.linear(*net->var_head->ptr(0)->as<nn::Linear>(), "var_head.0", f);
  return cost;
}

}  // namespace stun
