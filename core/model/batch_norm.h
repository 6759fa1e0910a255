#pragma once
// The backbones' BatchNorm: LibTorch's BatchNorm2d (same defaults, state and
// names, so checkpoints and torchvision files load as before), whose
// training-mode statistics span every rank of a data-parallel job while a
// reducer is set (core/dist/world.h sets it for a job's lifetime). Then
// each layer sums its per-channel count, sum and sum of squares over the
// ranks, in double precision and differentiably (the backward sums the
// gradients of those statistics over the ranks too), so N ranks normalise
// by the whole batch's mean and variance, as one process with the whole
// batch does: torch.nn.SyncBatchNorm's semantics. Without a reducer (one
// process) and in eval mode it is BatchNorm2d itself, to the bit.
//
// Internal to torch-heavy targets: includes torch/torch.h.

#include <functional>

#include <torch/torch.h>

namespace stun {

// Sums a CPU double tensor over the ranks (in place or not; returns the sum).
using BatchStatsReducer = std::function<torch::Tensor(const torch::Tensor&)>;
void set_batch_norm_reducer(BatchStatsReducer reducer);

// BatchNorm2d's parameters and buffers under its names (weight, bias,
// running_mean, running_var, num_batches_tracked) and its defaults (eps
// 1e-5, momentum 0.1, affine, running statistics); one process computes
// exactly what torch::nn::BatchNorm2d computes (the same torch::batch_norm).
class SyncedBatchNorm2dImpl : public torch::nn::Cloneable<SyncedBatchNorm2dImpl> {
 public:
  explicit SyncedBatchNorm2dImpl(int64_t num_features);
  void reset() override;
  torch::Tensor forward(const torch::Tensor& input);
  void pretty_print(std::ostream& stream) const override;

  int64_t num_features;
  double eps = 1e-5, momentum = 0.1;
  torch::Tensor weight, bias, running_mean, running_var, num_batches_tracked;
};
TORCH_MODULE(SyncedBatchNorm2d);

}  // namespace stun
