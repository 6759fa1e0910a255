#include "core/train/embed.h"

#include <atomic>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>

#include "core/eval/histogram_spread.h"
#include "core/model/preprocess.h"
#include "core/util/error.h"
#include "core/util/threads.h"

namespace stun {
namespace fs = std::filesystem;
namespace {

// Decodes and preprocesses images in order on worker threads, at most
// `ahead` images in front of the consumer.
class ImagePipeline {
 public:
  ImagePipeline(const fs::path& root, const std::vector<std::string>& names, int size, int threads,
                size_t ahead)
      : root_(root), names_(names), size_(size), ahead_(ahead), slots_(names.size()) {
    for (int t = 0; t < std::max(1, threads); ++t) workers_.emplace_back([this] { work(); });
  }
  ~ImagePipeline() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    cv_.notify_all();
    for (auto& w : workers_) w.join();
  }

  // The preprocessed image i ([3, S, S]); rethrows its loading error.
  torch::Tensor take(size_t i) {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [&] { return slots_[i].ready; });
    consumed_ = i + 1;
    cv_.notify_all();
    Slot s = std::move(slots_[i]);
    slots_[i] = Slot{};
    if (s.error) std::rethrow_exception(s.error);
    return s.tensor;
  }

 private:
  struct Slot {
    bool ready = false;
    torch::Tensor tensor;
    std::exception_ptr error;
  };

  void work() {
    c10::InferenceMode guard;
    for (;;) {
      size_t i;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        cv_.wait(lock,
                 [&] { return stop_ || (next_ < names_.size() && next_ < consumed_ + ahead_); });
        if (stop_ || next_ >= names_.size()) return;
        i = next_++;
      }
      Slot s;
      try {
        s.tensor = preprocess_image(read_image(root_ / names_[i]), size_);
      } catch (...) {
        s.error = std::current_exception();
      }
      s.ready = true;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        slots_[i] = std::move(s);
      }
      cv_.notify_all();
    }
  }

  fs::path root_;
  const std::vector<std::string>& names_;
  int size_;
  size_t ahead_;
  std::vector<Slot> slots_;
  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable cv_;
  size_t next_ = 0, consumed_ = 0;
  bool stop_ = false;
};

}  // namespace

Embeddings embed_images(PlaceNet& net, const fs::path& root, const std::vector<std::string>& names,
                        const EmbedOptions& opt, const std::string& stage, const JobContext& ctx) {
  if (opt.batch < 1) throw StunError("embedding batch size must be at least 1");
  if (opt.input_size < 16) throw StunError("input size must be at least 16 pixels");
  const int64_t n = int64_t(names.size()), dim = net->dim();
  Embeddings out;
  out.mu = MatrixF(n, dim);
  if (net->has_variance()) out.sigma_sq = MatrixF(n, dim);
  if (n == 0) return out;
  const bool was_training = net->is_training();
  net->eval();
  const int loaders = opt.loader_threads > 0 ? opt.loader_threads : std::max(1, hardware_threads());
  ImagePipeline pipeline(root, names, opt.input_size, loaders, size_t(opt.batch) * 3);
  c10::InferenceMode guard;
  for (int64_t b0 = 0; b0 < n; b0 += opt.batch) {
    ctx.check_stop();
    ctx.report(stage, double(b0), double(n));
    const int64_t b1 = std::min(n, b0 + opt.batch);
    std::vector<torch::Tensor> images;
    for (int64_t i = b0; i < b1; ++i) images.push_back(pipeline.take(size_t(i)));
    const PlaceOutput o = net->forward(stack_images(images));
    const torch::Tensor mu = o.mu.contiguous().to(torch::kFloat32);
    std::memcpy(out.mu.row(b0), mu.data_ptr<float>(), size_t((b1 - b0) * dim) * sizeof(float));
    if (net->has_variance()) {
      // The evaluation's variance: exp of the unshifted head output.
      const torch::Tensor var = o.s.exp().contiguous().to(torch::kFloat32);
      std::memcpy(out.sigma_sq.row(b0), var.data_ptr<float>(),
                  size_t((b1 - b0) * dim) * sizeof(float));
    }
  }
  ctx.report(stage, double(n), double(n));
  if (was_training) net->train();
  return out;
}

torch::Tensor load_image_batch(const fs::path& root, const std::vector<std::string>& names,
                               const EmbedOptions& opt) {
  const int loaders = opt.loader_threads > 0 ? opt.loader_threads : std::max(1, hardware_threads());
  ImagePipeline pipeline(root, names, opt.input_size, loaders, names.size());
  std::vector<torch::Tensor> images;
  for (size_t i = 0; i < names.size(); ++i) images.push_back(pipeline.take(i));
  return stack_images(images);
}

MethodDescriptors embed_dataset(PlaceNet& net, const std::string& method_name,
                                const std::string& kind, const PlaceDataset& dataset,
                                const EmbedOptions& opt, const JobContext& ctx) {
  MethodDescriptors m;
  m.name = method_name;
  m.kind = kind;
  Embeddings db =
      embed_images(net, dataset.db_root, dataset.db_images, opt, method_name + " database", ctx);
  Embeddings q =
      embed_images(net, dataset.q_root, dataset.q_images, opt, method_name + " queries", ctx);
  m.db_mu = std::move(db.mu);
  m.q_mu = std::move(q.mu);
  m.db_sigma_sq = std::move(db.sigma_sq);
  m.q_sigma_sq = std::move(q.sigma_sq);
  return m;
}

}  // namespace stun
