// Training throughput: one teacher step and one student step of this
// project against PyTorch eager, same architecture, weights, inputs, batch
// and threads, in one run.
//
//   bench_train [--arch small|resnet50|both] [--threads N] [--rounds R] [--seconds S]
//               [--size PX] [--tuples B] [--negatives N] [--batch M]
//
// The nets and batches are the presets': `small` at the cpu preset's 64 px,
// 8 tuples of 1 query + 1 positive + 4 negatives and 32 student images;
// ResNet-50 at the paper preset's 200 px, 8 tuples with 10 negatives and 32
// student images (the flags override them for both nets). A step is what
// the trainers run (core/train/steps.h): train mode, BatchNorm affine
// frozen, the triplet loss or the student loss, backward and Adam. PyTorch
// (bench/train_reference.py) writes random-weight STUN-layout checkpoints
// that both sides load. Rounds alternate which side goes first; each side
// loads the checkpoint afresh, takes one untimed step (whose loss both
// print: they must agree) and then times steps for S seconds; the best
// round counts. Image decoding is left out on both sides: the trainers
// decode the next batch on another thread while the current one trains.
//
// The allocator matters as much as the arithmetic here. `stun` serves every
// block from glibc's heap and keeps freed memory there (keep_freed_memory(),
// core/util/threads.h), and so does this benchmark; the timed PyTorch runs
// get the same policy through GLIBC_TUNABLES. One further PyTorch run per
// step with glibc's defaults, as a user's `python train.py` runs, is shown
// for comparison.
//
// What each of the project's choices gives is measured once per step
// beside the rounds: the step in NCHW (LibTorch's default layout) with the
// heap policy, and in NCHW with the earlier policy (blocks above 32 MiB
// still from mmap). FLOP per image come from the layers' shapes, forward
// and backward as the step trains them (core/model/flops.h), and the sgemm
// anchor is measured in this run (bench/utilisation.h).

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <iostream>
#include <string>

#include <malloc.h>
#include <unistd.h>

#include "bench/bench_support.h"
#include "bench/utilisation.h"
#include "core/model/device_choice.h"
#include "core/model/flops.h"
#include "core/model/presets.h"
#include "core/train/model_file.h"
#include "core/train/steps.h"
#include "core/util/error.h"
#include "core/util/threads.h"

namespace fs = std::filesystem;

namespace {

struct Shape {
  std::string arch;  // small | resnet50
  int size = 0, tuples = 0, negatives = 0, batch = 0;
  double lr = 0, weight_decay = 0, margin = 0.1;
};

struct Options {
  std::string arch = "both";
  // Set in a child that times the earlier allocator policy in a fresh
  // process (a heap that has grown would serve it from its free blocks).
  std::string child_ckpt, child_which;
  int threads = 0, rounds = 2, size = 0, tuples = 0, negatives = 0, batch = 0;
  double seconds = 10;
};

struct Rate {
  double images_per_second = 0, first_loss = 0;
  long long trainable = 0;
  double flops_per_image = 0, flops_forward = 0;  // forward + backward, forward
};

// The project's step as it runs: channels-last weights. NCHW is measured
// once per step beside it, and so is the earlier allocator policy, in a
// child process (older_rate).
struct Setting {
  bool channels_last = true;
};

using stun::bench::python;
using stun::bench::run;

double field(const std::string& out, const std::string& key) {
  const auto at = out.find(key + " ");
  if (at == std::string::npos)
    throw stun::StunError("no '" + key + "' in PyTorch's output: " + out);
  return std::stod(out.substr(at + key.size() + 1));
}

Shape shape_for(const std::string& arch, const Options& o) {
  const stun::Preset p = stun::preset_by_name(arch == "small" ? "cpu" : "paper");
  Shape s;
  s.arch = arch;
  s.size = o.size > 0 ? o.size : p.input_size;
  s.tuples = o.tuples > 0 ? o.tuples : p.batch_size;
  s.negatives = o.negatives > 0 ? o.negatives : p.negatives_per_tuple;
  s.batch = o.batch > 0 ? o.batch : p.student_batch_size;
  s.lr = p.learning_rate;
  s.weight_decay = p.weight_decay;
  return s;
}

// What keep_freed_memory() sets, as glibc tunables for another process: the
// largest mmap threshold (32 MiB), no block from mmap, and a trim threshold
// no heap reaches.
constexpr const char* kKeepFreedMemory =
    "GLIBC_TUNABLES=glibc.malloc.mmap_threshold=33554432:glibc.malloc.mmap_max=0:"
    "glibc.malloc.trim_threshold="
    "18446744073709551615 ";

Rate pytorch_rate(const fs::path& ckpt, bool student, const Shape& s, int threads, double seconds,
                  bool same_allocator = true) {
  char lr[64], wd[64];
  std::snprintf(lr, sizeof lr, "%.9g", s.lr);
  std::snprintf(wd, sizeof wd, "%.9g", s.weight_decay);
  const std::string out =
      run(std::string(same_allocator ? kKeepFreedMemory : "") + python() +
          " " STUN_TRAIN_REFERENCE " step '" + ckpt.string() + "' --which " +
          (student ? "student" : "teacher") + " --arch " + s.arch + " --size " +
          std::to_string(s.size) + " --tuples " + std::to_string(s.tuples) + " --negatives " +
          std::to_string(s.negatives) + " --batch " + std::to_string(s.batch) + " --lr " + lr +
          " --weight-decay " + wd + " --threads " + std::to_string(threads) + " --seconds " +
          std::to_string(seconds));
  Rate r;
  r.images_per_second = field(out, "images_per_second");
  r.first_loss = field(out, "first_loss");
  r.trainable = (long long)field(out, "trainable_parameters");
  return r;
}

Rate project_rate(const fs::path& ckpt, bool student, const Shape& s, double seconds,
                  Setting setting = {}) {
  stun::LoadedModel m = stun::load_model(ckpt, s.size);
  stun::PlaceNet net = stun::trainable_net(m, ckpt.string());
  net->train();
  if (setting.channels_last) stun::use_channels_last(*net);  // as the trainers do
  const std::vector<torch::Tensor> params = stun::trainable_parameters(*net);
  torch::optim::Adam opt(params, torch::optim::AdamOptions(s.lr).weight_decay(s.weight_decay));
  Rate r;
  for (const auto& p : params) r.trainable += (long long)p.numel();
  const stun::NetworkCost cost = stun::network_cost(net, s.size, s.size);
  r.flops_per_image = cost.training();
  r.flops_forward = cost.forward;
  std::function<torch::Tensor()> loss;
  int64_t images = 0;
  torch::Tensor q, db, x, mu_t;
  stun::TupleBatchSpec spec;
  spec.margin = s.margin;
  spec.negatives_per_tuple = s.negatives;
  const std::vector<int64_t> negatives(size_t(s.tuples), s.negatives);
  if (student) {
    torch::manual_seed(1);
    x = torch::randn({s.batch, 3, s.size, s.size});
    mu_t =
        torch::nn::functional::normalize(torch::randn({s.batch, net->dim()}),
                                         torch::nn::functional::NormalizeFuncOptions().p(2).dim(1));
    images = s.batch;
    loss = [&] {
      return stun::student_batch_loss(net, x, mu_t, stun::StudentLossForm::kReference,
                                      stun::TeacherLoss::kTriplet);
    };
  } else {
    torch::manual_seed(0);
    q = torch::randn({s.tuples, 3, s.size, s.size});
    db = torch::randn({s.tuples * (1 + s.negatives), 3, s.size, s.size});
    images = int64_t(s.tuples) * (2 + s.negatives);
    loss = [&] { return stun::tuple_batch_loss(net, q, db, negatives, spec); };
  }
  r.first_loss = stun::optimizer_step(opt, loss());  // also the warm-up
  int64_t n = 0;
  double elapsed = 0;
  const auto t0 = std::chrono::steady_clock::now();
  do {
    stun::optimizer_step(opt, loss());
    n += images;
    elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  } while (elapsed < seconds || n < 2 * images);
  r.images_per_second = double(n) / elapsed;
  return r;
}

std::string shape_flags(const Shape& s) {
  return " --arch " + s.arch + " --size " + std::to_string(s.size) + " --tuples " +
         std::to_string(s.tuples) + " --negatives " + std::to_string(s.negatives) + " --batch " +
         std::to_string(s.batch);
}

// The NCHW step under the allocator policy before 2026-12-25 (mmap
// threshold 32 MiB, no trim, blocks above the threshold from mmap), in a
// fresh child of this executable.
Rate older_rate(const fs::path& ckpt, bool student, const Shape& s, int threads, double seconds) {
  const std::string self = fs::read_symlink("/proc/self/exe").string();
  const std::string out =
      run("'" + self + "'" + shape_flags(s) + " --threads " + std::to_string(threads) +
          " --seconds " + std::to_string(seconds) + " --child-ckpt '" + ckpt.string() +
          "' --child-which " + (student ? "student" : "teacher"));
  Rate r;
  r.images_per_second = field(out, "images_per_second");
  r.first_loss = field(out, "first_loss");
  return r;
}

void bench(const std::string& arch, const Options& o, int threads,
           const stun::bench::SgemmAnchor& anchor, const fs::path& dir) {
  const Shape s = shape_for(arch, o);
  const fs::path out = dir / arch;
  run(python() + " " STUN_TRAIN_REFERENCE " models '" + out.string() + "' --arch " + arch);
  for (const bool student : {false, true}) {
    const fs::path ckpt = out / (student ? "student.pth.tar" : "teacher.pth.tar");
    if (student)
      std::printf("\n%s student step: %d images of %d x %d, %d threads, %.0f s per round\n",
                  arch.c_str(), s.batch, s.size, s.size, threads, o.seconds);
    else
      std::printf(
          "\n%s teacher step: %d tuples (query, positive, %d negatives: %d images) of %d x %d, "
          "%d threads, %.0f s per round\n",
          arch.c_str(), s.tuples, s.negatives, s.tuples * (2 + s.negatives), s.size, s.size,
          threads, o.seconds);
    Rate best_ours, best_torch;
    for (int r = 0; r < o.rounds; ++r) {
      Rate ours, theirs;
      if (r % 2 == 0) {
        ours = project_rate(ckpt, student, s, o.seconds);
        theirs = pytorch_rate(ckpt, student, s, threads, o.seconds);
      } else {
        theirs = pytorch_rate(ckpt, student, s, threads, o.seconds);
        ours = project_rate(ckpt, student, s, o.seconds);
      }
      std::printf(
          "  round %d: project %8.2f images/s, PyTorch %8.2f images/s   first loss %.7g / %.7g\n",
          r + 1, ours.images_per_second, theirs.images_per_second, ours.first_loss,
          theirs.first_loss);
      std::fflush(stdout);
      if (ours.trainable != theirs.trainable)
        throw stun::StunError(
            "the two sides train different parameters: " + std::to_string(ours.trainable) +
            " against " + std::to_string(theirs.trainable));
      const double rel = std::abs(ours.first_loss - theirs.first_loss) /
                         std::max(1e-12, std::abs(theirs.first_loss));
      if (!(rel < 1e-3))
        throw stun::StunError("the two sides' first losses differ (" +
                              std::to_string(ours.first_loss) + " against " +
                              std::to_string(theirs.first_loss) + "): not the same step");
      if (ours.images_per_second > best_ours.images_per_second) best_ours = ours;
      if (theirs.images_per_second > best_torch.images_per_second) best_torch = theirs;
    }
    const Rate nchw = project_rate(ckpt, student, s, o.seconds, {false});
    const Rate older = older_rate(ckpt, student, s, threads, o.seconds);
    const Rate plain = pytorch_rate(ckpt, student, s, threads, o.seconds, false);
    const double gflop = best_ours.flops_per_image / 1e9;
    std::printf("  %.3f GFLOP per image (forward %.3f, backward %.3f), %lld trainable parameters\n",
                gflop, best_ours.flops_forward / 1e9,
                (best_ours.flops_per_image - best_ours.flops_forward) / 1e9, best_ours.trainable);
    const auto line = [&](const char* what, double rate) {
      std::printf("  %-58s %8.2f images/s  %s\n", what, rate,
                  stun::bench::utilisation(rate * gflop, anchor).c_str());
    };
    line("project, stun's step (channels-last)", best_ours.images_per_second);
    line("project, NCHW", nchw.images_per_second);
    line("project, NCHW, blocks above 32 MiB from mmap (before; a fresh process)",
         older.images_per_second);
    line("PyTorch eager, NCHW, same allocator policy", best_torch.images_per_second);
    line("PyTorch eager, NCHW, glibc's defaults", plain.images_per_second);
    std::printf(
        "  %s %s step: ratio %.3f (project / PyTorch, same policy; >= 1 means the project is not "
        "slower)\n",
        arch.c_str(), student ? "student" : "teacher",
        best_ours.images_per_second / best_torch.images_per_second);
    std::fflush(stdout);
  }
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  bool sgemm_only = false;
  for (int i = 1; i < argc; i += 2) {
    const std::string k = argv[i];
    if (k == "--sgemm-only") {
      sgemm_only = true;
      --i;
      continue;
    }
    if (i + 1 >= argc) {
      std::cerr << "bench_train: " << k << " needs a value\n";
      return 2;
    }
    const std::string v = argv[i + 1];
    if (k == "--arch" && (v == "small" || v == "resnet50" || v == "both"))
      o.arch = v;
    else if (k == "--threads")
      o.threads = std::stoi(v);
    else if (k == "--rounds")
      o.rounds = std::stoi(v);
    else if (k == "--seconds")
      o.seconds = std::stod(v);
    else if (k == "--size")
      o.size = std::stoi(v);
    else if (k == "--tuples")
      o.tuples = std::stoi(v);
    else if (k == "--negatives")
      o.negatives = std::stoi(v);
    else if (k == "--batch")
      o.batch = std::stoi(v);
    else if (k == "--child-ckpt")
      o.child_ckpt = v;
    else if (k == "--child-which" && (v == "teacher" || v == "student"))
      o.child_which = v;
    else {
      std::cerr << "bench_train: unknown option or value: " << k << " " << v << "\n";
      return 2;
    }
  }
  const fs::path dir = fs::temp_directory_path() / ("stun_bench_train_" + std::to_string(getpid()));
  try {
    stun::use_thread_count_in_torch();
    const int threads = stun::set_thread_count(o.threads);
    if (!o.child_ckpt.empty()) {
      // The earlier policy: what keep_freed_memory() set before 2026-12-25.
      mallopt(M_MMAP_THRESHOLD, 32 * 1024 * 1024);
      mallopt(M_TRIM_THRESHOLD, -1);
      const Shape s = shape_for(o.arch, o);
      const Rate r = project_rate(o.child_ckpt, o.child_which == "student", s, o.seconds, {false});
      std::printf("images_per_second %.4f\nfirst_loss %.9g\n", r.images_per_second, r.first_loss);
      return 0;
    }
    stun::keep_freed_memory();  // as stun's main() does
    if (sgemm_only) {
      stun::bench::print_sgemm_line();
      return 0;
    }
    fs::create_directories(dir);
    std::printf(
        "training steps, project (LibTorch) against the sgemm rate and PyTorch eager, best of %d "
        "rounds\n",
        o.rounds);
    const stun::bench::SgemmAnchor anchor = stun::bench::measure_sgemm(threads);
    stun::bench::print_anchor(anchor, threads);
    for (const std::string arch : {"small", "resnet50"})
      if (o.arch == "both" || o.arch == arch) bench(arch, o, threads, anchor, dir);
    fs::remove_all(dir);
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "bench_train: " << e.what() << "\n";
    std::error_code ec;
    fs::remove_all(dir, ec);
    return 1;
  }
}
