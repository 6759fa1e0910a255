#pragma once
// The torch side of core/model/device_choice.h: the torch::Device in effect and the
// transfers to and from it. Includes torch headers: only for torch-heavy code.

#include <torch/types.h>

#include "core/model/device_choice.h"

namespace stun {

// The torch::Device chosen by set_device (the CPU by default).
torch::Device compute_device();

// `t` on the compute device. On CUDA a CPU tensor is pinned and copied
// asynchronously; on the CPU it is returned as it is.
torch::Tensor to_compute(const torch::Tensor& t);

// `t` on the CPU, contiguous, for copying into the engine's matrices.
torch::Tensor to_host(const torch::Tensor& t);

}  // namespace stun
