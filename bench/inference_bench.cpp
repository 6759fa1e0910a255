// ResNet-50-GeM inference speed: this project against PyTorch, same weights,
// same thread count, same batch of random 200 x 200 images, in one run.
//
//   bench_inference [--threads N] [--batch B] [--seconds S] [--size PX] [--rounds R]
//
// PyTorch (python3-torch, tests/python/stun_reference.py) writes a STUN-layout
// ResNet-50 student checkpoint with random weights; the project loads it with
// its own torch.save reader. The two are timed in alternating rounds (R each,
// best taken) so a busy machine affects both alike. Only the network is
// timed: image decoding is the same OpenCV/libpng work in both and is left out.
// Rounds alternate which side goes first.

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>

#include "bench/bench_support.h"
#include "core/model/device_choice.h"
#include "core/train/embed.h"
#include "core/train/model_file.h"
#include "core/util/error.h"
#include "core/util/threads.h"

namespace fs = std::filesystem;

namespace {

struct Options {
  int threads = 0, batch = 16, size = 200, rounds = 4;
  double seconds = 15;
};

using stun::bench::python;
using stun::bench::run;

double pytorch_images_per_second(const fs::path& ckpt, const Options& o, int threads) {
  const std::string out =
      run(python() + " " STUN_REFERENCE_SCRIPT " bench '" + ckpt.string() + "' --arch resnet50" +
          " --size " + std::to_string(o.size) + " --batch " + std::to_string(o.batch) +
          " --threads " + std::to_string(threads) + " --seconds " + std::to_string(o.seconds));
  const auto at = out.find("images_per_second ");
  if (at == std::string::npos) throw stun::StunError("unexpected PyTorch output: " + out);
  return std::stod(out.substr(at + 18));
}

double project_images_per_second(stun::Embedder& model, const Options& o) {
  torch::manual_seed(0);
  const torch::Tensor x = torch::randn({o.batch, 3, o.size, o.size});
  c10::InferenceMode guard;
  model.run(x);  // warm-up
  int64_t n = 0;
  const auto t0 = std::chrono::steady_clock::now();
  double elapsed = 0;
  do {
    model.run(x);
    n += o.batch;
    elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  } while (elapsed < o.seconds);
  return double(n) / elapsed;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--threads")
      o.threads = std::stoi(v);
    else if (k == "--batch")
      o.batch = std::stoi(v);
    else if (k == "--seconds")
      o.seconds = std::stod(v);
    else if (k == "--size")
      o.size = std::stoi(v);
    else if (k == "--rounds")
      o.rounds = std::stoi(v);
    else {
      std::cerr << "unknown option " << k << "\n";
      return 2;
    }
  }
  try {
    stun::use_thread_count_in_torch();
    const int threads = stun::set_thread_count(o.threads);
    const fs::path dir =
        fs::temp_directory_path() / ("stun_bench_inference_" + std::to_string(getpid()));
    fs::create_directories(dir);
    std::cout << "writing a random-weight ResNet-50 STUN checkpoint with PyTorch...\n";
    run(python() + " " STUN_REFERENCE_SCRIPT " models '" + dir.string() +
        "' --arch resnet50 --size " + std::to_string(o.size) + " --images 1 > /dev/null");
    stun::LoadedModel m = stun::load_model(dir / "ckpt.pth.tar", o.size);
    stun::Embedder model(m);
    model.set_training(false);
    model.use_channels_last();  // as stun embed runs it
    // PyTorch's own TorchScript export of the same net, run in this process:
    // separates the network code from the process around it.
    stun::LoadedModel ts = stun::load_model(dir / "student_script.pt", o.size);
    stun::Embedder script(ts);
    std::printf(
        "ResNet-50-GeM student (mu + sigma^2), %d x %d, batch %d, %d threads, %.0f s per "
        "round, best of %d rounds\n",
        o.size, o.size, o.batch, threads, o.seconds, o.rounds);
    double best_ours = 0, best_torch = 0;
    for (int r = 0; r < o.rounds; ++r) {
      // Alternate which side goes first, so neither always runs after the other.
      double ours = 0, theirs = 0;
      if (r % 2 == 0) {
        ours = project_images_per_second(model, o);
        theirs = pytorch_images_per_second(dir / "ckpt.pth.tar", o, threads);
      } else {
        theirs = pytorch_images_per_second(dir / "ckpt.pth.tar", o, threads);
        ours = project_images_per_second(model, o);
      }
      const double scripted = project_images_per_second(script, o);
      std::printf(
          "  round %d: project %.2f images/s, PyTorch %.2f images/s (PyTorch's TorchScript "
          "export of the net, run by the project: %.2f)\n",
          r + 1, ours, theirs, scripted);
      std::fflush(stdout);
      best_ours = std::max(best_ours, ours);
      best_torch = std::max(best_torch, theirs);
    }
    std::printf(
        "project  %.2f images/s\nPyTorch  %.2f images/s\nratio    %.3f (project / "
        "PyTorch; >= 1 means the project is not slower)\n",
        best_ours, best_torch, best_ours / best_torch);
    fs::remove_all(dir);
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "bench_inference: " << e.what() << "\n";
    return 1;
  }
}
