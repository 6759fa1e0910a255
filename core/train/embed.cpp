#include "core/train/embed.h"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <deque>
#include <limits>
#include <mutex>
#include <thread>

#include "core/eval/histogram_spread.h"
#include "core/eval/mls.h"
#include "core/jobs/pooled_run.h"
#include "core/model/device.h"
#include "core/model/preprocess.h"
#include "core/util/atomic_file.h"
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
  std::vector<std::thread> workers_;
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
  torch::NoGradGuard no_grad;
  for (auto& p : net_->parameters())
    if (p.dim() == 4) p.set_data(p.contiguous(at::MemoryFormat::ChannelsLast));
  channels_last_ = true;
}

bool Embedder::is_training() const { return net_ ? net_->is_training() : script_->is_training(); }

void Embedder::set_training(bool on) {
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
    for (int i = 0; i < passes_; ++i) mus.push_back(net_->forward(input).mu);
    const torch::Tensor all = torch::stack(mus);  // [T, B, D]
    mu = all.mean(0);
    var = (all - mu.unsqueeze(0)).square().mean(0);  // population variance of the passes
  } else if (net_) {
    const PlaceOutput o = net_->forward(input);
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
  STUN_CHECK(mu.dim() == 2 && mu.size(0) == b && mu.size(1) == dim_,
             "model returned mu of another shape");
  mu = to_host(mu).to(torch::kFloat32);
  if (sigma_dim_ > 0) {
    STUN_CHECK(var.defined() && var.dim() == 2 && var.size(0) == b && var.size(1) == sigma_dim_,
               "model returned sigma_sq of another shape");
    var = to_host(var).to(torch::kFloat32);
  }
  return {mu, var};
}

Embeddings embed_images(Embedder model, const fs::path& root, const std::vector<std::string>& names,
                        const EmbedOptions& opt, const std::string& stage, const JobContext& ctx) {
  if (opt.batch < 1) throw StunError("embedding batch size must be at least 1");
  if (opt.input_size < 16) throw StunError("input size must be at least 16 pixels");
  const int64_t n = int64_t(names.size()), dim = model.dim(), sdim = model.sigma_dim();
  Embeddings out;
  out.mu = MatrixF(n, dim);
  if (sdim > 0) out.sigma_sq = MatrixF(n, sdim);
  if (n == 0) return out;
  const bool was_training = model.is_training();
  model.set_training(false);
  if (opt.channels_last) model.use_channels_last();
  const int loaders = opt.loader_threads > 0 ? opt.loader_threads : std::max(1, hardware_threads());
  ImagePipeline pipeline(root, names, opt.input_size, loaders, size_t(opt.batch) * 3, opt.images);
  c10::InferenceMode guard;
  for (int64_t b0 = 0; b0 < n; b0 += opt.batch) {
    ctx.check_stop();
    ctx.report(stage, double(b0), double(n));
    const int64_t b1 = std::min(n, b0 + opt.batch);
    std::vector<torch::Tensor> images;
    for (int64_t i = b0; i < b1; ++i) images.push_back(pipeline.take(size_t(i)));
    const auto [mu, var] = model.run(stack_images(images));
    std::memcpy(out.mu.row(b0), mu.data_ptr<float>(), size_t((b1 - b0) * dim) * sizeof(float));
    if (sdim > 0) {
      std::memcpy(out.sigma_sq.row(b0), var.data_ptr<float>(),
                  size_t((b1 - b0) * sdim) * sizeof(float));
    }
  }
  ctx.report(stage, double(n), double(n));
  if (was_training) model.set_training(true);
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

MethodDescriptors embed_dataset(Embedder model, const std::string& method_name,
                                const std::string& kind, const PlaceDataset& dataset,
                                const EmbedOptions& opt, const JobContext& ctx) {
  MethodDescriptors m;
  m.name = method_name;
  m.kind = kind;
  Embeddings db =
      embed_images(model, dataset.db_root, dataset.db_images, opt, method_name + " database", ctx);
  Embeddings q =
      embed_images(model, dataset.q_root, dataset.q_images, opt, method_name + " queries", ctx);
  m.db_mu = std::move(db.mu);
  m.q_mu = std::move(q.mu);
  m.db_sigma_sq = std::move(db.sigma_sq);
  m.q_sigma_sq = std::move(q.sigma_sq);
  return m;
}

ModelSpec parse_model_spec(const std::string& value) {
  const auto eq = value.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == value.size()) {
    throw StunError("--model '" + value + "': expected NAME=CKPT or NAME=CKPT:mls");
  }
  ModelSpec spec;
  spec.name = value.substr(0, eq);
  std::string file = value.substr(eq + 1);
  const std::string suffix = ":mls";
  if (file.size() > suffix.size() &&
      file.compare(file.size() - suffix.size(), suffix.size(), suffix) == 0) {
    spec.mls = true;
    file.resize(file.size() - suffix.size());
  }
  spec.file = file;
  return spec;
}

RunFile embed_run(const PlaceDataset& dataset, const std::vector<ModelSpec>& models,
                  const EmbedRunOptions& opt, const JobContext& ctx) {
  if (models.empty()) throw StunError("embed: no model given");
  std::vector<MethodDescriptors> methods;
  std::vector<ModelInfo> infos;
  for (const ModelSpec& spec : models) {
    for (const auto& m : methods) {
      if (m.name == spec.name) throw StunError("the method name '" + spec.name + "' is used twice");
    }
    LoadedModel lm =
        load_model(spec.file, opt.input_size_override > 0 ? opt.input_size_override : 200);
    if (opt.input_size_override > 0) lm.info.input_size = opt.input_size_override;
    if (spec.mls) {
      if (lm.info.sigma_dim != lm.info.dim) {
        throw StunError(spec.file.string() +
                        ": MLS ranking (:mls) needs a variance per dimension (a PFE model); " +
                        "this model has Ds = " + std::to_string(lm.info.sigma_dim));
      }
      lm.info.kind = "pfe_mls";
    }
    if (opt.on_model) opt.on_model(spec, lm.info);
    // The same file embedded before (pfe and pfe_mls): reuse its descriptors.
    const auto same = std::find_if(models.begin(), models.begin() + long(methods.size()),
                                   [&](const ModelSpec& s) { return s.file == spec.file; });
    if (same != models.begin() + long(methods.size())) {
      MethodDescriptors copy = methods[size_t(same - models.begin())];
      copy.name = spec.name;
      copy.kind = lm.info.kind;
      methods.push_back(std::move(copy));
      infos.push_back(lm.info);
      continue;
    }
    EmbedOptions eo;
    eo.batch = opt.batch;
    eo.input_size = lm.info.input_size;
    eo.channels_last = true;  // the model is loaded here for inference only
    Embedder embedder(lm);
    std::string label = spec.name;
    if (lm.info.kind == "mc_dropout") {
      embedder.set_passes(opt.mc_passes);
      label += " (" + std::to_string(opt.mc_passes) + " passes)";
      torch::manual_seed(1);  // reproducible passes
    }
    MethodDescriptors md = embed_dataset(embedder, label, lm.info.kind, dataset, eo, ctx);
    md.name = spec.name;
    try {
      validate_descriptors(md, dataset);
    } catch (const StunError& e) {
      // NaN or infinite output: the weights themselves are damaged.
      throw StunError(spec.file.string() +
                      ": the model's output is unusable (damaged weights?): " + e.what());
    }
    methods.push_back(std::move(md));
    infos.push_back(lm.info);
  }
  const double radius = opt.radius_m > 0 ? opt.radius_m : dataset.stun_radius();
  RunFile run = build_run(dataset, std::move(methods), radius, opt.k, ctx);
  for (size_t i = 0; i < run.methods.size(); ++i) {
    const ModelInfo& info = infos[i];
    MethodRecord& m = run.methods[i];
    if (models[i].mls) {
      MlsOptions mo;
      mo.k = opt.k;
      m.retrieval = mls_search(m.db_mu, m.db_sigma_sq, m.q_mu, m.q_sigma_sq, mo, ctx);
      m.notes = "ranked by the mutual likelihood score; dists = -MLS";
    }
    m.backbone = info.source == "TorchScript" ? "torchscript" : to_string(info.net.arch);
    m.loss = info.loss;
    m.checkpoint = fs::absolute(models[i].file).string();
    m.input_size = info.input_size;
    const auto warning = info.sidecar.find("warning");
    if (warning != info.sidecar.end() && warning->is_string())
      m.warning = warning->get<std::string>();
    // A best.pt's sidecar holds the curves up to its epoch; the run's whole
    // history is in last.pt's sidecar beside it.
    nlohmann::ordered_json side = info.sidecar;
    const fs::path last_side = sidecar_path(models[i].file.parent_path() / "last.pt");
    if (models[i].file.filename() == "best.pt" && fs::exists(last_side)) {
      try {
        side = nlohmann::ordered_json::parse(read_text_file(last_side));
      } catch (const std::exception&) {
        side = info.sidecar;  // unreadable: keep the checkpoint's own
      }
    }
    const auto curves = side.find("curves");
    if (curves != side.end() && curves->is_object()) {
      TrainingCurves tc;
      tc.name = m.name;
      for (const auto& [key, values] : curves->items()) {
        if (!values.is_array()) continue;
        std::vector<double> v;
        for (const auto& x : values) {
          if (x.is_number())
            v.push_back(x.get<double>());
          else if (x.is_null())  // an epoch without a value (EpochCurves::from_json)
            v.push_back(std::numeric_limits<double>::quiet_NaN());
        }
        if (v.size() == values.size()) tc.series.push_back({key, std::move(v)});
      }
      if (!tc.series.empty()) run.training.push_back(std::move(tc));
    }
  }
  return run;
}

RunFile embed_places(const std::vector<std::pair<std::string, PlaceDataset>>& places,
                     const std::vector<ModelSpec>& models, const EmbedRunOptions& opt,
                     const JobContext& ctx) {
  if (places.empty()) throw StunError("embed: no dataset given");
  if (places.size() == 1 && places.front().first.empty()) {
    return embed_run(places.front().second, models, opt, ctx);
  }
  std::vector<std::pair<std::string, RunFile>> runs;
  for (const auto& [name, dataset] : places) {
    try {
      runs.emplace_back(name, embed_run(dataset, models, opt, ctx));
    } catch (const StunError& e) {
      throw StunError("city '" + name + "': " + e.what());
    }
  }
  return pool_runs(runs);
}

}  // namespace stun
