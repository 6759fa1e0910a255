#include "core/train/pfe.h"

#include <algorithm>
#include <chrono>
#include <numeric>
#include <random>

#include "core/dist/world.h"
#include "core/eval/positives.h"
#include "core/model/baseline_losses.h"
#include "core/model/device.h"
#include "core/train/embed.h"
#include "core/train/epoch_loop.h"
#include "core/train/model_file.h"
#include "core/train/steps.h"
#include "core/train/training_run.h"
#include "core/util/error.h"

namespace stun {
namespace fs = std::filesystem;
namespace {

// GeM features [N, D] of root/name for every name (the frozen backbone,
// eval mode). In a data-parallel job each rank computes a share of whole
// batches and every rank gets all rows.
torch::Tensor features_of(PlaceNet& net, const fs::path& root,
                          const std::vector<std::string>& names, const EmbedOptions& eo,
                          const std::string& stage, const JobContext& ctx) {
  std::vector<torch::Tensor> parts;
  World& world = World::get();
  const int64_t total = int64_t(names.size());
  const Share mine = world.share(0, (total + eo.batch - 1) / eo.batch);
  const int64_t first = std::min(total, mine.begin * eo.batch);
  const int64_t n = std::min(total, mine.end * eo.batch);
  for (int64_t b0 = first; b0 < n; b0 += eo.batch) {
    ctx.check_stop();
    ctx.report(stage, double(b0 - first), double(n - first));
    const int64_t b1 = std::min(n, b0 + eo.batch);
    const std::vector<std::string> chunk(names.begin() + b0, names.begin() + b1);
    const torch::Tensor x = load_image_batch(root, chunk, eo);
    torch::NoGradGuard no_grad;
    parts.push_back(net->features(to_compute(x)));
  }
  ctx.report(stage, double(n - first), double(n - first));
  if (!world.active()) return torch::cat(parts, 0);
  const torch::Tensor local =
      parts.empty() ? torch::zeros({0, net->dim()}) : torch::cat(parts, 0).cpu();
  return to_compute(world.allgather_rows(local, stage + ": gathering the features"));
}

// (query, database) index pairs within the non-trivial positive radius.
std::vector<std::pair<int64_t, int64_t>> positive_pairs(const PlaceDataset& d) {
  const Positives p = positives_within_radius(d.utm_db, d.utm_q, d.stun_radius());
  std::vector<std::pair<int64_t, int64_t>> pairs;
  for (int64_t q = 0; q < p.num_queries(); ++q)
    for (const int64_t* it = p.begin(q); it != p.end(q); ++it) pairs.emplace_back(q, *it);
  return pairs;
}

struct PairFeatures {
  torch::Tensor mu_q, mu_db, f_q, f_db;
};

PairFeatures pair_features(const torch::Tensor& fq, const torch::Tensor& fdb) {
  namespace F = torch::nn::functional;
  const auto norm = F::NormalizeFuncOptions().p(2).dim(1);
  return {F::normalize(fq, norm), F::normalize(fdb, norm), fq, fdb};
}

torch::Tensor head(PlaceNet& net, const torch::Tensor& f) {
  return net->var_head->forward(f) + 1e-6;
}

torch::Tensor batch_loss(PlaceNet& net, const PairFeatures& pf, const torch::Tensor& qi,
                         const torch::Tensor& di) {
  return mls_loss(pf.mu_q.index_select(0, qi), head(net, pf.f_q.index_select(0, qi)),
                  pf.mu_db.index_select(0, di), head(net, pf.f_db.index_select(0, di)));
}

std::vector<std::pair<std::string, double>> curve_row(const PfeEpoch& e) {
  return {{"epoch", e.epoch},
          {"loss", e.loss},
          {"val_loss", e.val_loss},
          {"sigma_sq_mean", e.sigma_sq_mean},
          {"learning_rate", e.learning_rate},
          {"seconds", e.seconds}};
}

// One epoch of PFE's variance head for the epoch loop: the positive pairs
// of the training split in a seeded order, the MLS loss on the frozen
// backbone's features, validation MLS loss; best.pt by it.
class PfeEpochs : public EpochTrainer {
 public:
  PfeEpochs(const PfeTrainOptions& opt, PlaceNet& net, PfeTrainResult& result,
            const PairFeatures& train, const PairFeatures& val,
            std::vector<std::pair<int64_t, int64_t>> train_pairs,
            const std::vector<std::pair<int64_t, int64_t>>& val_pairs)
      : opt_(opt),
        net_(net),
        result_(result),
        tr_(train),
        va_(val),
        train_pairs_(std::move(train_pairs)),
        vq_(index_tensor(val_pairs, true)),
        vd_(index_tensor(val_pairs, false)) {}

  void restore(const nlohmann::json& s) {
    result_.best_epoch = s.at("best_epoch").get<int>();
    best_val_ = s.at("best_val_loss").get<double>();
  }

  int64_t begin_epoch(int epoch, const nlohmann::json&, const JobContext&) override {
    order_.resize(train_pairs_.size());
    std::iota(order_.begin(), order_.end(), size_t(0));
    std::mt19937_64 rng(opt_.seed * 1000003ULL + uint64_t(epoch));
    std::shuffle(order_.begin(), order_.end(), rng);
    int64_t n = int64_t(order_.size());
    if (opt_.max_steps_per_epoch > 0) n = std::min(n, opt_.max_steps_per_epoch * batch_size());
    n_ = n;
    return n;
  }

  int64_t batch_size() const override { return opt_.preset.student_batch_size; }

  torch::Tensor batch_loss(int64_t b0) override {
    const int64_t b1 = std::min(n_, b0 + batch_size());
    // This rank's share of the batch's pairs (all of them in one process).
    const Share mine = World::get().share(b0, b1);
    std::vector<int64_t> qi, di;
    for (int64_t i = mine.begin; i < mine.end; ++i) {
      qi.push_back(train_pairs_[order_[size_t(i)]].first);
      di.push_back(train_pairs_[order_[size_t(i)]].second);
    }
    const torch::Tensor q = to_compute(torch::tensor(qi, torch::kInt64));
    const torch::Tensor d = to_compute(torch::tensor(di, torch::kInt64));
    if (mine.size() == 0) return empty_share_loss({head(net_, tr_.f_q.index_select(0, q))});
    const torch::Tensor loss = ::stun::batch_loss(net_, tr_, q, d);
    return mine.size() == b1 - b0 ? loss : loss * share_weight(mine.size(), b1 - b0);
  }

  void validate(const JobContext&) override {
    torch::NoGradGuard no_grad;
    val_loss_ = ::stun::batch_loss(net_, va_, vq_, vd_).item<double>();
    sigma_sq_mean_ = head(net_, va_.f_q).mean().item<double>();
  }

  std::vector<std::pair<std::string, double>> record(const EpochTotals& t) override {
    rec_ = {};
    rec_.epoch = t.epoch;
    rec_.loss = t.loss;
    rec_.val_loss = val_loss_;
    rec_.sigma_sq_mean = sigma_sq_mean_;
    rec_.learning_rate = t.learning_rate;
    rec_.seconds = t.seconds;
    result_.epochs.push_back(rec_);
    return curve_row(rec_);
  }

  EpochVerdict verdict(const EpochTotals& t, const EpochCurves&) override {
    EpochVerdict v;
    v.improved = rec_.val_loss < best_val_;
    if (v.improved) best_val_ = rec_.val_loss, result_.best_epoch = t.epoch;
    v.sidecar["preset"] = to_json(opt_.preset);
    v.sidecar["teacher"] = fs::absolute(opt_.teacher).string();
    v.sidecar["seed"] = opt_.seed;
    v.sidecar["epoch"] = t.epoch;
    v.sidecar["learning_rate"] = t.learning_rate;
    v.sidecar["best_epoch"] = result_.best_epoch;
    v.sidecar["best_val_loss"] = best_val_;
    v.sidecar["metrics"] = {{"val_loss", rec_.val_loss}, {"loss", rec_.loss}};
    return v;
  }

  void epoch_saved() override {
    if (opt_.on_epoch) opt_.on_epoch(rec_);
  }

  // What last.pt records before the first epoch ends (an interrupt there).
  nlohmann::ordered_json initial_sidecar(double lr) const {
    nlohmann::ordered_json j;
    j["preset"] = to_json(opt_.preset);
    j["teacher"] = fs::absolute(opt_.teacher).string();
    j["seed"] = opt_.seed;
    j["epoch"] = -1;
    j["learning_rate"] = lr / opt_.preset.lr_decay;
    j["best_epoch"] = -1;
    j["best_val_loss"] = best_val_;
    return j;
  }

 private:
  static torch::Tensor index_tensor(const std::vector<std::pair<int64_t, int64_t>>& pairs,
                                    bool first) {
    std::vector<int64_t> v;
    v.reserve(pairs.size());
    for (const auto& p : pairs) v.push_back(first ? p.first : p.second);
    return to_compute(torch::tensor(v, torch::kInt64));
  }

  const PfeTrainOptions& opt_;
  PlaceNet& net_;
  PfeTrainResult& result_;
  const PairFeatures& tr_;
  const PairFeatures& va_;
  const std::vector<std::pair<int64_t, int64_t>> train_pairs_;
  const torch::Tensor vq_, vd_;
  std::vector<size_t> order_;
  int64_t n_ = 0;
  double best_val_ = 1e300, val_loss_ = 0, sigma_sq_mean_ = 0;
  PfeEpoch rec_;
};

// The teacher PFE starts from: a PlaceNet without a variance head.
LoadedModel load_teacher(const PfeTrainOptions& opt) {
  LoadedModel teacher = load_model(opt.teacher, opt.preset.input_size);
  trainable_net(teacher, opt.teacher.string());
  if (teacher.net->has_variance()) {
    throw StunError(opt.teacher.string() + ": has a variance head; PFE starts from a teacher");
  }
  return teacher;
}

// The PFE model: the teacher's network and input size with a softplus
// variance head of D values (sigma^2 itself).
ModelInfo pfe_model_info(const ModelInfo& teacher) {
  ModelInfo info;
  info.net = teacher.net;
  info.net.has_variance = true;
  info.net.variance_dim = 0;
  info.net.variance_activation = VarianceActivation::kSoftplus;
  info.input_size = teacher.input_size;
  info.kind = "pfe";
  info.loss = teacher.loss.empty() ? "triplet" : teacher.loss;
  return info;
}

// The records of the epochs before where --resume continues, from last.pt's curves.
void append_resumed_epochs(const EpochCurves& curves, std::vector<PfeEpoch>& epochs) {
  for (size_t i = 0; i < curves.size(); ++i) {
    PfeEpoch e;
    e.epoch = int(curves.at("epoch", i));
    e.loss = curves.at("loss", i);
    e.val_loss = curves.at("val_loss", i);
    e.sigma_sq_mean = curves.at("sigma_sq_mean", i);
    e.learning_rate = curves.at("learning_rate", i);
    e.seconds = curves.at("seconds", i);
    epochs.push_back(e);
  }
}

// --resume: `net` and `start` become last.pt's, the epochs before it go to
// `epochs`. Returns the trainer's state from last.pt's sidecar (for
// PfeEpochs::restore).
nlohmann::json resume_from_last(const EpochLoop& loop, PlaceNet& net, EpochStart& start,
                                std::vector<PfeEpoch>& epochs) {
  nlohmann::json state;
  ResumePoint r = loop.resume([&](const nlohmann::json& s) {
    state = {{"best_epoch", s.at("best_epoch")}, {"best_val_loss", s.at("best_val_loss")}};
  });
  net = r.last.net;
  start = std::move(r.start);
  append_resumed_epochs(start.curves, epochs);
  return state;
}

// A fresh run: `net` takes the teacher's weights and keeps its own freshly
// initialised variance head.
void copy_teacher_weights(const LoadedModel& teacher, PlaceNet& net, const fs::path& file) {
  std::vector<std::pair<std::string, torch::Tensor>> state;
  for (const auto& p : teacher.net->named_parameters()) state.emplace_back(p.key(), p.value());
  for (const auto& b : teacher.net->named_buffers()) state.emplace_back(b.key(), b.value());
  for (const auto& p : net->named_parameters()) {
    if (p.key().rfind("var_head", 0) == 0) state.emplace_back(p.key(), p.value().detach().clone());
  }
  assign_state(net, state, file.string());
}

// Only the variance head trains.
void freeze_backbone(PlaceNet& net) {
  for (auto& p : net->backbone->parameters()) p.set_requires_grad(false);
  net->eval();
}

// The frozen backbone's features of a split's queries and database, with
// progress as "features SPLIT queries" and "features SPLIT database".
PairFeatures split_features(PlaceNet& net, const PlaceDataset& d, const EmbedOptions& eo,
                            const std::string& split, const JobContext& ctx) {
  // Which of the two runs first is the compiler's choice: both are arguments of one call.
  return pair_features(
      features_of(net, d.q_root, d.q_images, eo, "features " + split + " queries", ctx),
      features_of(net, d.db_root, d.db_images, eo, "features " + split + " database", ctx));
}

}  // namespace

PfeTrainResult train_pfe(const PfeTrainOptions& opt, const JobContext& ctx) {
  validate(opt.preset);
  PlaceDataset train = opt.train, val = opt.val;
  check_training_split(train, "training");
  check_training_split(val, "validation");
  const TrainingRun run(opt.out_dir, "train-baseline");
  PfeTrainResult result;

  const LoadedModel teacher = load_teacher(opt);
  result.bad_images = handle_bad_images(train, val, opt.skip_bad_images, opt.out_dir, ctx);
  const ModelInfo info = pfe_model_info(teacher.info);

  torch::manual_seed(opt.seed);
  PlaceNet net(info.net);  // EpochLoop::run moves it to the compute device
  const EpochLoop loop(
      run, {opt.preset.student_epochs, opt.preset.lr_decay, opt.preset.weight_decay, "next_pair"});
  EpochStart start;
  start.learning_rate = opt.preset.student_learning_rate;
  nlohmann::json resume_state;
  if (opt.resume) {
    resume_state = resume_from_last(loop, net, start, result.epochs);
  } else {
    copy_teacher_weights(teacher, net, opt.teacher);
  }
  freeze_backbone(net);

  EmbedOptions eo;
  eo.input_size = info.input_size;
  eo.batch = 64;
  const PairFeatures tr = split_features(net, train, eo, "train", ctx);
  const PairFeatures va = split_features(net, val, eo, "val", ctx);
  auto train_pairs = positive_pairs(train), val_pairs = positive_pairs(val);
  if (train_pairs.empty()) throw StunError("PFE: no training query has a positive");
  if (val_pairs.empty()) throw StunError("PFE: no validation query has a positive");
  PfeEpochs epochs(opt, net, result, tr, va, std::move(train_pairs), val_pairs);
  if (opt.resume) {
    epochs.restore(resume_state);
  } else {
    start.last_sidecar = epochs.initial_sidecar(start.learning_rate);
    start.last_sidecar["curves"] = start.curves.to_json();
  }
  loop.run(epochs, net, info, std::move(start), ctx);
  result.best_checkpoint = run.best();
  result.last_checkpoint = run.last();
  return result;
}

}  // namespace stun
