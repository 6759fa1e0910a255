#pragma once
// The one device every model, tensor and batch follows, chosen once per
// process (`--device auto|cpu|cuda`), and LibTorch's thread count. A
// torch-free header (app/main.cpp includes it); the definitions link LibTorch
// (stun_model). core/model/device.h gives the torch::Device and the transfers.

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

// Makes LibTorch's intra-op pool follow set_thread_count (core/util/threads.h)
// from now on, starting with the count in effect. Every program that runs
// LibTorch calls it once, before set_thread_count.
void use_thread_count_in_torch();

}  // namespace stun
