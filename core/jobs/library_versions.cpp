// Versions read from the libraries themselves where they can say (HDF5,
// matio, OpenBLAS at run time), else from the headers this build compiled
// against (LibTorch, OpenCV, Eigen).

#include "core/jobs/library_versions.h"

#include <dlfcn.h>
#include <hdf5.h>
#include <matio.h>
#include <torch/version.h>

#include <Eigen/Core>
#include <filesystem>
#include <opencv2/core/version.hpp>

extern "C" void cblas_sgemm();  // only its address is taken: which library holds it

namespace stun {
namespace {

// The BLAS the dynamic linker bound cblas_sgemm to: its resolved file, and
// OpenBLAS's own description (version, kernel, threading) when it is one.
std::string blas_version() {
  std::string where = "unknown library";
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&cblas_sgemm), &info) != 0 && info.dli_fname != nullptr) {
    std::error_code ec;
    const std::filesystem::path real = std::filesystem::canonical(info.dli_fname, ec);
    where = ec ? std::string(info.dli_fname) : real.string();
  }
  using Text = char* (*)();
  auto config = reinterpret_cast<Text>(dlsym(RTLD_DEFAULT, "openblas_get_config"));
  auto core = reinterpret_cast<Text>(dlsym(RTLD_DEFAULT, "openblas_get_corename"));
  if (config == nullptr) return where;
  std::string text = config();
  if (core != nullptr) text += ", kernel " + std::string(core());
  return text + " (" + where + ")";
}

}  // namespace

std::vector<std::pair<std::string, std::string>> library_versions() {
  unsigned h5_major = 0, h5_minor = 0, h5_release = 0;
  H5get_libversion(&h5_major, &h5_minor, &h5_release);
  int mat_major = 0, mat_minor = 0, mat_release = 0;
  Mat_GetLibraryVersion(&mat_major, &mat_minor, &mat_release);
  auto dotted = [](auto a, auto b, auto c) {
    return std::to_string(a) + "." + std::to_string(b) + "." + std::to_string(c);
  };
  return {
      {"LibTorch", TORCH_VERSION},
      {"OpenCV", CV_VERSION},
      {"HDF5", dotted(h5_major, h5_minor, h5_release)},
      {"matio", dotted(mat_major, mat_minor, mat_release)},
      {"Eigen", dotted(EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION)},
      {"BLAS", blas_version()},
  };
}

}  // namespace stun
