#pragma once
// The arithmetic anchor of bench_inference and bench_train: how fast this
// machine multiplies matrices, measured in the same run on the same
// threads, so that a network's GFLOP/s reads as a fraction of it.
//
// Two figures. The process's own sgemm (torch::mm, that is OpenBLAS, with
// whatever kernel this process has: OPENBLAS_CORETYPE may pin one, as the
// project's golden tests pin Haswell's AVX2 kernel), and the sgemm of a
// child of this executable with OPENBLAS_CORETYPE unset, i.e. the kernel
// OpenBLAS picks for this CPU (SkylakeX's AVX-512 one on an AVX-512 CPU).
// oneDNN, under LibTorch's convolutions, picks its own instructions
// whatever OpenBLAS does, so the second is the fair ceiling for the
// networks. 2 FLOP per multiply-add, as the networks are counted
// (core/model/flops.h).
//
// This header includes torch/torch.h: for the torch benchmarks only.

#include <dlfcn.h>

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>

#include "bench/bench_support.h"

namespace stun::bench {

// OpenBLAS's name for the kernel it runs, or "unknown" for another BLAS.
inline std::string blas_kernel() {
  using CoreName = char* (*)();
  // NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast): dlsym's result
  auto* f = reinterpret_cast<CoreName>(dlsym(RTLD_DEFAULT, "openblas_get_corename"));
  const char* name = f ? f() : nullptr;
  return name && *name ? name : "unknown";
}

// n x n x n float products for `seconds`, in three bursts; the best burst's
// GFLOP/s.
inline double sgemm_gflops(int64_t n = 2048, double seconds = 3) {
  torch::manual_seed(0);
  const torch::Tensor a = torch::randn({n, n}), b = torch::randn({n, n});
  torch::Tensor c = torch::empty({n, n});
  for (int i = 0; i < 2; ++i) torch::mm_out(c, a, b);  // warm-up
  double best = 0;
  for (int burst = 0; burst < 3; ++burst) {
    int calls = 0;
    const auto t0 = std::chrono::steady_clock::now();
    double elapsed = 0;
    do {
      torch::mm_out(c, a, b);
      ++calls;
      elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    } while (elapsed < seconds / 3);
    best = std::max(best, 2.0 * double(n) * double(n) * double(n) * calls / elapsed / 1e9);
  }
  return best;
}

struct SgemmAnchor {
  double process_gflops = 0, cpu_gflops = 0;
  std::string process_kernel, cpu_kernel;
  // The higher of the two: the ceiling the fractions are read against.
  double ceiling() const { return std::max(process_gflops, cpu_gflops); }
};

// For the child: `EXE --sgemm-only --threads N` prints this line and exits.
inline void print_sgemm_line() {
  std::printf("sgemm_gflops %.3f kernel %s\n", sgemm_gflops(), blas_kernel().c_str());
}

inline SgemmAnchor measure_sgemm(int threads) {
  SgemmAnchor a;
  a.process_gflops = sgemm_gflops();
  a.process_kernel = blas_kernel();
  const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
  const std::string out = run("env -u OPENBLAS_CORETYPE '" + self + "' --sgemm-only --threads " +
                              std::to_string(threads));
  char kernel[64] = {0};
  if (std::sscanf(out.c_str(), "sgemm_gflops %lf kernel %63s", &a.cpu_gflops, kernel) != 2)
    throw StunError("unexpected sgemm child output: " + out);
  a.cpu_kernel = kernel;
  return a;
}

inline void print_anchor(const SgemmAnchor& a, int threads) {
  std::printf(
      "sgemm (2048 x 2048 x 2048, %d threads): %.1f GFLOP/s in this process (OpenBLAS kernel "
      "%s), %.1f GFLOP/s with the kernel OpenBLAS picks for this CPU (%s, a child process)\n",
      threads, a.process_gflops, a.process_kernel.c_str(), a.cpu_gflops, a.cpu_kernel.c_str());
}

// "123.4 GFLOP/s, 61% of this process's sgemm, 34% of the CPU's".
inline std::string utilisation(double gflops, const SgemmAnchor& a) {
  char buf[160];
  std::snprintf(buf, sizeof buf,
                "%.1f GFLOP/s = %.0f%% of this process's sgemm, %.0f%% of the CPU's", gflops,
                100 * gflops / a.process_gflops, 100 * gflops / a.cpu_gflops);
  return buf;
}

}  // namespace stun::bench
