#include "core/model/batch_norm.h"

#include <mutex>

namespace stun {
namespace {

std::mutex reducer_mutex;
BatchStatsReducer& reducer() {
  static BatchStatsReducer r;
  return r;
}

// Sums over the ranks in the forward pass, and the gradient over the ranks
// in the backward: every rank's loss depends on every rank's statistics.
class AllReduceSum : public torch::autograd::Function<AllReduceSum> {
 public:
  static torch::Tensor forward(torch::autograd::AutogradContext*, const torch::Tensor& x) {
    return reducer()(x.clone());
  }
  static torch::autograd::tensor_list backward(torch::autograd::AutogradContext*,
                                               torch::autograd::tensor_list grads) {
    return {reducer()(grads[0].contiguous().clone())};
  }
};

}  // namespace

void set_batch_norm_reducer(BatchStatsReducer r) {
  std::lock_guard<std::mutex> lock(reducer_mutex);
  reducer() = std::move(r);
}

SyncedBatchNorm2dImpl::SyncedBatchNorm2dImpl(int64_t features) : num_features(features) { reset(); }

void SyncedBatchNorm2dImpl::reset() {
  weight = register_parameter("weight", torch::ones({num_features}));
  bias = register_parameter("bias", torch::zeros({num_features}));
  running_mean = register_buffer("running_mean", torch::zeros({num_features}));
  running_var = register_buffer("running_var", torch::ones({num_features}));
  num_batches_tracked = register_buffer("num_batches_tracked", torch::zeros({}, torch::kLong));
}

void SyncedBatchNorm2dImpl::pretty_print(std::ostream& stream) const {
  stream << "stun::SyncedBatchNorm2d(" << num_features << ", eps=" << eps
         << ", momentum=" << momentum << ")";
}

torch::Tensor SyncedBatchNorm2dImpl::forward(const torch::Tensor& x) {
  TORCH_CHECK(x.dim() == 4, "SyncedBatchNorm2d: expected 4-D input (got ", x.dim(), "-D)");
  if (!is_training() || !reducer()) {
    // As torch::nn::BatchNorm2d: count the batch, then the native kernel.
    if (is_training()) {
      torch::NoGradGuard no_grad;
      num_batches_tracked += 1;
    }
    return torch::batch_norm(x, weight, bias, running_mean, running_var, is_training(), momentum,
                             eps, at::globalContext().userEnabledCuDNN());
  }
  const int64_t c = x.size(1);
  const double local_n = c > 0 ? double(x.numel()) / double(c) : 0.0;
  // Per channel: sum and sum of squares in double, and the count.
  const torch::Tensor sum = x.sum({0, 2, 3}, false, torch::kDouble);
  const torch::Tensor sumsq = (x * x).sum({0, 2, 3}, false, torch::kDouble);
  const torch::Tensor count = torch::full({1}, local_n, x.options().dtype(torch::kDouble));
  const torch::Tensor stats = AllReduceSum::apply(torch::cat({sum, sumsq, count}).cpu());
  const double n = stats[2 * c].item<double>();
  TORCH_CHECK(n > 1, "BatchNorm over the ranks: expected more than 1 value per channel, got ", n);
  const torch::Tensor mean = stats.narrow(0, 0, c) / n;
  const torch::Tensor var = (stats.narrow(0, c, c) / n - mean * mean).clamp_min(0);  // biased
  const torch::Tensor invstd = (var + eps).rsqrt();
  const auto shape = std::vector<int64_t>{1, c, 1, 1};
  const auto dev = x.device();
  torch::Tensor y =
      (x - mean.to(dev, x.scalar_type()).view(shape)) * invstd.to(dev, x.scalar_type()).view(shape);
  y = y * weight.view(shape) + bias.view(shape);
  torch::NoGradGuard no_grad;
  num_batches_tracked += 1;
  const torch::Tensor m = mean.detach().to(running_mean.options());
  const torch::Tensor v = (var.detach() * (n / (n - 1))).to(running_var.options());
  running_mean.mul_(1 - momentum).add_(m, momentum);
  running_var.mul_(1 - momentum).add_(v, momentum);
  return y;
}

}  // namespace stun
