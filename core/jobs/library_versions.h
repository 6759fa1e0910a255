#pragma once
// The libraries this build runs on and their versions, as the running
// process sees them (the GUI's Help > About).
// Torch-free header.

#include <string>
#include <utility>
#include <vector>

namespace stun {

// {name, version} for LibTorch, OpenCV, HDF5, matio, Eigen and the BLAS the
// process loaded (its library file, and OpenBLAS's configuration when it is
// OpenBLAS), in that order.
std::vector<std::pair<std::string, std::string>> library_versions();

}  // namespace stun
