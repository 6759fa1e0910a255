#pragma once
// The one device every model, tensor and batch follows, chosen once per
// process (`--device auto|cpu|cuda`). Torch-free; core/model/device.h gives
// the torch::Device and the transfers.

#include <string>

namespace stun {

enum class DeviceKind { kCpu, kCuda };

// Whether this LibTorch was built with CUDA and sees a GPU.
bool cuda_available();

// Sets the device from "auto" (CUDA when available, else the CPU), "cpu" or
// "cuda". Throws StunError for another word, and for "cuda" where
// cuda_available() is false. Returns the device in effect.
DeviceKind set_device(const std::string& choice);

// The device in effect: the CPU until set_device chooses otherwise.
DeviceKind device_kind();

// "cpu" or "cuda:0", for messages and sidecars.
std::string device_name();

}  // namespace stun
