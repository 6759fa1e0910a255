#include "core/model/device_choice.h"

#include <ATen/Parallel.h>
#include <torch/cuda.h>

#include <atomic>

#include "core/util/error.h"
#include "core/util/threads.h"

namespace stun {
namespace {

std::atomic<DeviceKind> g_device{DeviceKind::kCpu};

}  // namespace

bool cuda_available() { return torch::cuda::is_available(); }

DeviceKind set_device(const std::string& choice) {
  DeviceKind kind;
  if (choice == "auto") {
    kind = cuda_available() ? DeviceKind::kCuda : DeviceKind::kCpu;
  } else if (choice == "cpu") {
    kind = DeviceKind::kCpu;
  } else if (choice == "cuda") {
    if (!cuda_available()) {
      throw StunError(
          "--device cuda: this LibTorch sees no CUDA device (torch::cuda::is_available() is "
          "false: a CPU-only build, no driver, or no GPU); use --device cpu or auto, or build "
          "against a CUDA LibTorch (docs/getting-started.md, 'Building against another LibTorch')");
    }
    kind = DeviceKind::kCuda;
  } else {
    throw StunError("--device expects auto, cpu or cuda, got '" + choice + "'");
  }
  g_device = kind;
  return kind;
}

DeviceKind device_kind() { return g_device; }

std::string device_name() { return g_device == DeviceKind::kCuda ? "cuda:0" : "cpu"; }

void use_thread_count_in_torch() {
  add_thread_count_listener([](int n) { at::set_num_threads(n); });
}

}  // namespace stun
