#include "core/train/embed.h"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstring>
#include <future>
#include <mutex>
#include <thread>
#include <utility>

#include "core/dist/world.h"
#include "core/eval/histogram_spread.h"  // read_image
#include "core/model/device.h"
#include "core/model/preprocess.h"
#include "core/train/worker_threads.h"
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
                size_t ahead, std::shared_ptr<ImageCache> cache)
      : root_(root),
        names_(names),
        size_(size),
        ahead_(ahead),
        cache_(std::move(cache)),
        slots_(names.size()) {
    // On the pool's long-lived threads (core/train/worker_threads.h).
    for (int t = 0; t < std::max(1, threads); ++t)
      workers_.push_back(WorkerThreads::shared().run([this] { work(); }));
  }
  ~ImagePipeline() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    cv_.notify_all();
    for (auto& w : workers_) w.wait();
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
        const std::string path = dataset_image_path(root_.string(), names_[i]);
        auto decode = [&] { return rgb_at_input_size(read_image(path), size_); };
        s.tensor = normalised_tensor(
            cache_ ? cache_->get(path + "@" + std::to_string(size_), decode) : decode());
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
  std::shared_ptr<ImageCache> cache_;
  std::vector<Slot> slots_;
  std::vector<std::future<void>> workers_;
  std::mutex mutex_;
  std::condition_variable cv_;
  size_t next_ = 0, consumed_ = 0;
  bool stop_ = false;
};

}  // namespace

Embedder::Embedder(PlaceNet net)
    : net_(std::move(net)), dim_(net_->dim()), sigma_dim_(net_->sigma_dim()) {
  net_->to(compute_device());
}

Embedder::Embedder(const LoadedModel& model)
    : net_(model.net),
      script_(model.script),
      dim_(model.info.dim),
      sigma_dim_(model.info.sigma_dim) {
  STUN_CHECK(net_ || script_, "Embedder: no model");
  if (net_) {
    dim_ = net_->dim();
    sigma_dim_ = net_->sigma_dim();
  }
}

void Embedder::set_passes(int passes) {
  if (passes < 1) throw StunError("the number of MC Dropout passes must be at least 1");
  passes_ = passes;
  if (net_) {
    const bool mc = net_->options().dropout_p > 0 && passes_ > 1;
    sigma_dim_ = mc ? net_->dim() : net_->sigma_dim();
  }
}

void Embedder::use_channels_last() {
  if (!net_) return;
  stun::use_channels_last(*net_);
  channels_last_ = true;
}

bool Embedder::fold_for_inference() {
  if (!net_ || !FoldedNet::supported(net_)) return false;
  folded_ = std::make_shared<FoldedNet>(net_);
  return true;
}

bool Embedder::is_training() const { return net_ ? net_->is_training() : script_->is_training(); }

void Embedder::set_training(bool on) {
  if (on) folded_.reset();
  if (net_)
    net_->train(on);
  else
    script_->train(on);
}

std::pair<torch::Tensor, torch::Tensor> Embedder::run(const torch::Tensor& images) {
  torch::Tensor mu, var;
  const torch::Tensor on_device = to_compute(images);
  const torch::Tensor input =
      net_ && channels_last_ ? on_device.contiguous(at::MemoryFormat::ChannelsLast) : on_device;
  if (net_ && net_->options().dropout_p > 0 && passes_ > 1) {
    std::vector<torch::Tensor> mus;
    mus.reserve(size_t(passes_));
    for (int i = 0; i < passes_; ++i) mus.push_back(net_->forward(input).mu);
    const torch::Tensor all = torch::stack(mus);  // [T, B, D]
    mu = all.mean(0);
    var = (all - mu.unsqueeze(0)).square().mean(0);  // population variance of the passes
  } else if (net_) {
    const PlaceOutput o =
        folded_ && !net_->is_training() ? folded_->forward(on_device) : net_->forward(input);
    mu = o.mu;
    if (o.s.defined()) {
      // PFE and BTL heads output sigma^2; STUN's the unshifted log sigma^2.
      var = net_->options().variance_activation == VarianceActivation::kSoftplus ? o.s : o.s.exp();
    }
  } else {
    const c10::IValue r = script_->forward({input});
    if (r.isTuple()) {
      mu = r.toTupleRef().elements()[0].toTensor();
      var = r.toTupleRef().elements()[1].toTensor();
    } else {
      mu = r.toTensor();
    }
  }
  const int64_t b = images.size(0);
  STUN_CHECK_EQ(mu.sizes().vec(), (std::vector<int64_t>{b, dim_}),
                "model returned mu of another shape");
  mu = to_host(mu).to(torch::kFloat32);
  if (sigma_dim_ > 0) {
    STUN_CHECK(var.defined(), "model returned no sigma_sq");
    STUN_CHECK_EQ(var.sizes().vec(), (std::vector<int64_t>{b, sigma_dim_}),
                  "model returned sigma_sq of another shape");
    var = to_host(var).to(torch::kFloat32);
  }
  return {mu, var};
}

void embed_images_in_blocks(Embedder model, const fs::path& root,
                            const std::vector<std::string>& names, const EmbedOptions& opt,
                            const std::string& stage, int64_t block_rows,
                            const EmbeddingBlockFn& on_block, const JobContext& ctx) {
  if (opt.batch < 1) throw StunError("embedding batch size must be at least 1");
  if (opt.input_size < 16) throw StunError("input size must be at least 16 pixels");
  if (block_rows < 1) throw StunError("embedding block size must be at least 1 row");
  const int64_t n = int64_t(names.size()), dim = model.dim(), sdim = model.sigma_dim();
  if (n == 0) return;
  const bool was_training = model.is_training();
  model.set_training(false);
  if (!model.fold_for_inference() && opt.channels_last) model.use_channels_last();
  const int loaders = opt.loader_threads > 0 ? opt.loader_threads : std::max(1, hardware_threads());
  ImagePipeline pipeline(root, names, opt.input_size, loaders, size_t(opt.batch) * 3, opt.images);
  c10::InferenceMode guard;
  Embeddings block;
  int64_t first = 0;  // the block's first row
  for (int64_t b0 = 0; b0 < n; b0 += opt.batch) {
    ctx.check_stop();
    ctx.report(stage, double(b0), double(n));
    const int64_t b1 = std::min(n, b0 + opt.batch);
    std::vector<torch::Tensor> images;
    for (int64_t i = b0; i < b1; ++i) images.push_back(pipeline.take(size_t(i)));
    const auto [mu, var] = model.run(stack_images(images));
    // A batch may straddle two blocks.
    for (int64_t i = b0; i < b1;) {
      if (block.mu.rows == 0) {
        const int64_t rows = std::min(block_rows, n - first);
        block.mu = MatrixF(rows, dim);
        block.sigma_sq = MatrixF(sdim > 0 ? rows : 0, sdim);
      }
      const int64_t r = i - first, take = std::min(b1 - i, block.mu.rows - r);
      std::memcpy(block.mu.row(r), mu.data_ptr<float>() + (i - b0) * dim,
                  size_t(take * dim) * sizeof(float));
      if (sdim > 0) {
        std::memcpy(block.sigma_sq.row(r), var.data_ptr<float>() + (i - b0) * sdim,
                    size_t(take * sdim) * sizeof(float));
      }
      i += take;
      if (i - first == block.mu.rows) {
        const int64_t at = first;
        first = i;
        on_block(at, std::move(block));
        block = Embeddings();
      }
    }
  }
  ctx.report(stage, double(n), double(n));
  if (was_training) model.set_training(true);
}

Embeddings embed_images(Embedder model, const fs::path& root, const std::vector<std::string>& names,
                        const EmbedOptions& opt, const std::string& stage, const JobContext& ctx) {
  Embeddings out;
  out.mu = MatrixF(0, model.dim());  // no names: 0 rows, as the callback never comes
  if (model.sigma_dim() > 0) out.sigma_sq = MatrixF(0, model.sigma_dim());
  embed_images_in_blocks(
      std::move(model), root, names, opt, stage, std::max<int64_t>(1, int64_t(names.size())),
      [&](int64_t, Embeddings&& all) { out = std::move(all); }, ctx);
  return out;
}

Embeddings embed_images_shared(Embedder model, const fs::path& root,
                               const std::vector<std::string>& names, const EmbedOptions& opt,
                               const std::string& stage, const JobContext& ctx) {
  World& world = World::get();
  if (!world.active()) return embed_images(std::move(model), root, names, opt, stage, ctx);
  // Whole batches per rank, so each image is embedded in the batch one
  // process would embed it in.
  const int64_t batch = std::max<int64_t>(1, opt.batch);
  const int64_t batches = (int64_t(names.size()) + batch - 1) / batch;
  const Share mine = world.share(0, batches);
  const int64_t lo = std::min<int64_t>(int64_t(names.size()), mine.begin * batch);
  const int64_t hi = std::min<int64_t>(int64_t(names.size()), mine.end * batch);
  const int64_t dim = model.dim(), sigma_dim = model.sigma_dim();
  // Progress as the whole job's: this rank's fraction of its share.
  JobContext share_ctx = ctx;
  const double scale = hi > lo ? double(names.size()) / double(hi - lo) : 1.0;
  if (ctx.progress) {
    share_ctx.progress = [&ctx, scale](const Progress& p) {
      ctx.report(p.stage, p.done * scale, p.total * scale, p.detail);
    };
  }
  const Embeddings part = embed_images(
      std::move(model), root, std::vector<std::string>(names.begin() + lo, names.begin() + hi), opt,
      stage, share_ctx);
  auto gather = [&](const MatrixF& m, int64_t cols) {
    const torch::Tensor local =
        torch::from_blob(const_cast<float*>(m.data.data()), {m.rows, cols}, torch::kFloat);
    const torch::Tensor all = world.allgather_rows(local, stage + ": gathering the embeddings");
    MatrixF out(all.size(0), cols);
    std::memcpy(out.data.data(), all.contiguous().data_ptr<float>(),
                size_t(all.numel()) * sizeof(float));
    return out;
  };
  Embeddings out;
  out.mu = gather(part.mu, dim);
  if (sigma_dim > 0) out.sigma_sq = gather(part.sigma_sq, sigma_dim);
  return out;
}

torch::Tensor load_image_batch(const fs::path& root, const std::vector<std::string>& names,
                               const EmbedOptions& opt) {
  const int loaders = opt.loader_threads > 0 ? opt.loader_threads : std::max(1, hardware_threads());
  ImagePipeline pipeline(root, names, opt.input_size, loaders, names.size(), opt.images);
  std::vector<torch::Tensor> images;
  for (size_t i = 0; i < names.size(); ++i) images.push_back(pipeline.take(i));
  return stack_images(images);
}

}  // namespace stun
