// Network inference against the machine: what the nets cost, how fast the
// project runs them in each of its layouts, what fraction of the machine's
// sgemm rate that is, and PyTorch eager on the same weights and threads.
//
//   bench_inference [--arch small|resnet50|both] [--threads N] [--batch B]
//                   [--seconds S] [--rounds R]
//
// Per net (the small net at the cpu preset's 64 px in batches of 32;
// ResNet-50-GeM at the paper preset's 200 px in batches of 16; --batch
// overrides both), a random-weight STUN-layout student written by PyTorch
// (bench/train_reference.py, random BatchNorm statistics and affine) is
// loaded by the project's own torch.save reader and run in eval mode three
// ways: as LibTorch runs it by default (NCHW), with channels-last weights
// and inputs, and folded (core/model/folded_net.h: BatchNorm folded into
// the convolutions, oneDNN's blocked layout), which is what `stun embed`
// and training's cache refresh and validation run. PyTorch eager runs it
// NCHW, as torchvision does, under the same allocator policy (see
// bench_train), and once more with glibc's defaults. Rounds alternate which side goes first; the
// best round of each counts. Only the network is timed: decoding is the same OpenCV work on both
// sides and runs on other threads in `stun embed`.
//
// FLOP per image come from the layers' shapes (core/model/flops.h), and
// the sgemm anchor is measured in this run (bench/utilisation.h).

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>

#include <unistd.h>

#include "bench/bench_support.h"
#include "bench/utilisation.h"
#include "core/model/device_choice.h"
#include "core/model/flops.h"
#include "core/train/embed.h"
#include "core/train/model_file.h"
#include "core/util/error.h"
#include "core/util/threads.h"

namespace fs = std::filesystem;

namespace {

struct Options {
  std::string arch = "both";
  int threads = 0, batch = 0, rounds = 3;
  double seconds = 8;
};

using stun::bench::python;
using stun::bench::run;

constexpr const char* kKeepFreedMemory =
    "GLIBC_TUNABLES=glibc.malloc.mmap_threshold=33554432:glibc.malloc.mmap_max=0:"
    "glibc.malloc.trim_threshold=18446744073709551615 ";

double pytorch_images_per_second(const fs::path& ckpt, const std::string& arch, int size, int batch,
                                 int threads, double seconds, bool same_allocator = true) {
  const std::string out =
      run(std::string(same_allocator ? kKeepFreedMemory : "") + python() +
          " " STUN_TRAIN_REFERENCE " infer '" + ckpt.string() + "' --arch " + arch + " --size " +
          std::to_string(size) + " --batch " + std::to_string(batch) + " --threads " +
          std::to_string(threads) + " --seconds " + std::to_string(seconds));
  const auto at = out.find("images_per_second ");
  if (at == std::string::npos) throw stun::StunError("unexpected PyTorch output: " + out);
  return std::stod(out.substr(at + 18));
}

double images_per_second(stun::Embedder& model, const torch::Tensor& x, double seconds) {
  c10::InferenceMode guard;
  model.run(x);  // warm-up
  int64_t n = 0;
  const auto t0 = std::chrono::steady_clock::now();
  double elapsed = 0;
  do {
    model.run(x);
    n += x.size(0);
    elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  } while (elapsed < seconds || n < 2 * x.size(0));
  return double(n) / elapsed;
}

void bench(const std::string& arch, const Options& o, int threads,
           const stun::bench::SgemmAnchor& anchor, const fs::path& dir) {
  const bool small = arch == "small";
  const int size = small ? 64 : 200;
  const int batch = o.batch > 0 ? o.batch : (small ? 32 : 16);
  const fs::path out = dir / arch;
  run(python() + " " STUN_TRAIN_REFERENCE " models '" + out.string() + "' --arch " + arch);
  const fs::path ckpt = out / "student.pth.tar";
  // Three copies of the net: one per layout, as each changes its own weights.
  stun::LoadedModel nchw_model = stun::load_model(ckpt, size);
  stun::LoadedModel cl_model = stun::load_model(ckpt, size);
  stun::LoadedModel folded_model = stun::load_model(ckpt, size);
  stun::Embedder nchw(nchw_model), channels_last(cl_model), folded(folded_model);
  for (stun::Embedder* e : {&nchw, &channels_last, &folded}) e->set_training(false);
  channels_last.use_channels_last();
  if (!folded.fold_for_inference())
    throw stun::StunError("this LibTorch cannot fold the net (no oneDNN?)");
  const stun::NetworkCost cost = stun::network_cost(nchw_model.net, size, size);
  std::printf(
      "\n%s student (mu + sigma^2), %d x %d, batch %d, %d threads, %.0f s per round, best of %d "
      "rounds\n  %.3f GFLOP per image (%.3f G multiply-adds in %zu convolutions and linear "
      "layers)\n",
      small ? "small net" : "ResNet-50-GeM", size, size, batch, threads, o.seconds, o.rounds,
      cost.forward / 1e9, cost.forward / 2e9, cost.layers.size());
  torch::manual_seed(0);
  const torch::Tensor x = torch::randn({batch, 3, size, size});
  {
    // The three ways compute the same embeddings.
    c10::InferenceMode guard;
    const torch::Tensor a = nchw.run(x).first, b = channels_last.run(x).first,
                        c = folded.run(x).first;
    std::printf("  largest |mu| difference from NCHW: channels-last %.2e, folded %.2e\n",
                (b - a).abs().max().item<double>(), (c - a).abs().max().item<double>());
  }
  double best[5] = {0, 0, 0, 0, 0};  // NCHW, channels-last, folded, PyTorch (two policies)
  for (int r = 0; r < o.rounds; ++r) {
    double rate[4] = {0, 0, 0, 0};
    const auto ours = [&] {
      rate[0] = images_per_second(nchw, x, o.seconds);
      rate[1] = images_per_second(channels_last, x, o.seconds);
      rate[2] = images_per_second(folded, x, o.seconds);
    };
    const auto theirs = [&] {
      rate[3] = pytorch_images_per_second(ckpt, arch, size, batch, threads, o.seconds);
    };
    if (r % 2 == 0) {
      ours();
      theirs();
    } else {
      theirs();
      ours();
    }
    std::printf(
        "  round %d: project NCHW %.2f, channels-last %.2f, folded %.2f images/s; PyTorch "
        "%.2f images/s\n",
        r + 1, rate[0], rate[1], rate[2], rate[3]);
    std::fflush(stdout);
    for (int i = 0; i < 4; ++i) best[i] = std::max(best[i], rate[i]);
  }
  const double plain =
      pytorch_images_per_second(ckpt, arch, size, batch, threads, o.seconds, false);
  const char* names[5] = {"project, NCHW (LibTorch's default)", "project, channels-last",
                          "project, folded (stun's path)", "PyTorch eager, NCHW",
                          "PyTorch eager, NCHW, glibc's defaults"};
  best[4] = plain;
  for (int i = 0; i < 5; ++i)
    std::printf("  %-36s %8.2f images/s  %s\n", names[i], best[i],
                stun::bench::utilisation(best[i] * cost.forward / 1e9, anchor).c_str());
  std::printf("  ratio %.3f (stun's path / PyTorch; >= 1 means the project is not slower)\n",
              best[2] / best[3]);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  bool sgemm_only = false;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    if (k == "--sgemm-only") {
      sgemm_only = true;
      continue;
    }
    if (i + 1 >= argc) {
      std::cerr << "bench_inference: " << k << " needs a value\n";
      return 2;
    }
    const std::string v = argv[++i];
    if (k == "--arch" && (v == "small" || v == "resnet50" || v == "both"))
      o.arch = v;
    else if (k == "--threads")
      o.threads = std::stoi(v);
    else if (k == "--batch")
      o.batch = std::stoi(v);
    else if (k == "--seconds")
      o.seconds = std::stod(v);
    else if (k == "--rounds")
      o.rounds = std::stoi(v);
    else {
      std::cerr << "bench_inference: unknown option or value: " << k << " " << v << "\n";
      return 2;
    }
  }
  const fs::path dir =
      fs::temp_directory_path() / ("stun_bench_inference_" + std::to_string(getpid()));
  try {
    stun::use_thread_count_in_torch();
    const int threads = stun::set_thread_count(o.threads);
    stun::keep_freed_memory();  // as stun's main() does
    if (sgemm_only) {
      stun::bench::print_sgemm_line();
      return 0;
    }
    fs::create_directories(dir);
    std::printf("network inference, project (LibTorch) against the sgemm rate and PyTorch eager\n");
    const stun::bench::SgemmAnchor anchor = stun::bench::measure_sgemm(threads);
    stun::bench::print_anchor(anchor, threads);
    for (const std::string arch : {"small", "resnet50"})
      if (o.arch == "both" || o.arch == arch) bench(arch, o, threads, anchor, dir);
    fs::remove_all(dir);
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "bench_inference: " << e.what() << "\n";
    std::error_code ec;
    fs::remove_all(dir, ec);
    return 1;
  }
}
