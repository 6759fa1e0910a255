#include "core/model/device.h"

namespace stun {

torch::Device compute_device() {
  return device_kind() == DeviceKind::kCuda ? torch::Device(torch::kCUDA, 0)
                                            : torch::Device(torch::kCPU);
}

torch::Tensor to_compute(const torch::Tensor& t) {
  const torch::Device d = compute_device();
  if (!t.defined() || t.device() == d) return t;
  if (d.is_cuda() && t.device().is_cpu()) return t.pin_memory().to(d, /*non_blocking=*/true);
  return t.to(d);
}

torch::Tensor to_host(const torch::Tensor& t) {
  if (!t.defined()) return t;
  return t.device().is_cpu() ? t.contiguous() : t.to(torch::kCPU).contiguous();
}

}  // namespace stun
