#include "core/train/teacher.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <future>
#include <random>
#include <sstream>

#include "core/dist/world.h"
#include "core/eval/knn.h"
#include "core/eval/positives.h"
#include "core/eval/recognition.h"
#include "core/model/baseline_losses.h"
#include "core/model/device.h"
#include "core/model/losses.h"
#include "core/train/embed.h"
#include "core/train/epoch_loop.h"
#include "core/train/mining.h"
#include "core/train/model_file.h"
#include "core/train/steps.h"
#include "core/train/training_run.h"
#include "core/train/worker_threads.h"
#include "core/util/clock.h"
#include "core/util/error.h"

namespace stun {
namespace fs = std::filesystem;
namespace {

// recall@1 of the current model on a split (database and queries embedded).
double validation_recall1(PlaceNet& net, const PlaceDataset& val, const EmbedOptions& eo,
                          const JobContext& ctx) {
  const Embeddings db =
      embed_images_shared(net, val.db_root, val.db_images, eo, "val database", ctx);
  const Embeddings q = embed_images_shared(net, val.q_root, val.q_images, eo, "val queries", ctx);
  const Positives p = positives_within_radius(val.utm_db, val.utm_q, val.stun_radius());
  const auto qs = evaluated_queries(p);
  if (qs.empty()) throw StunError("validation split has no query with a positive");
  KnnOptions ko;
  ko.k = 1;
  return recall_at(knn_search(db.mu, q.mu, ko), p, qs, 1);
}

// A second negative for the quadruplet loss: a database image beyond
// posDistThr of the query, the positive and every negative of the tuple.
int64_t second_negative(const PlaceDataset& d, const Tuple& t, std::mt19937_64& rng) {
  const double thr2 = d.pos_dist_thr * d.pos_dist_thr;
  auto far = [&](int64_t c, double x, double y) {
    const double dx = d.utm_db(c, 0) - x, dy = d.utm_db(c, 1) - y;
    return dx * dx + dy * dy > thr2;
  };
  for (int attempt = 0; attempt < 1000; ++attempt) {
    const int64_t c = int64_t(rng() % uint64_t(d.num_db()));
    bool ok = far(c, d.utm_q(t.query, 0), d.utm_q(t.query, 1)) &&
              far(c, d.utm_db(t.positive, 0), d.utm_db(t.positive, 1));
    for (int64_t n : t.negatives) ok = ok && far(c, d.utm_db(n, 0), d.utm_db(n, 1));
    if (ok) return c;
  }
  return t.negatives.back();  // a degenerate split: fall back to a known negative
}

std::vector<std::pair<std::string, double>> curve_row(const EpochRecord& e) {
  return {{"epoch", e.epoch},
          {"loss", e.loss},
          {"recall@1", e.val_recall1},
          {"tuples", double(e.tuples)},
          {"skipped", double(e.skipped)},
          {"learning_rate", e.learning_rate},
          {"seconds", e.seconds},
          {"seconds_cache", e.seconds_cache},
          {"seconds_mining", e.seconds_mining},
          {"seconds_steps", e.seconds_steps},
          {"seconds_decode_wait", e.seconds_decode_wait},
          {"seconds_validation", e.seconds_validation}};
}

EpochRecord record_from(const EpochCurves& c, size_t i) {
  EpochRecord e;
  e.epoch = int(c.at("epoch", i));
  e.loss = c.at("loss", i);
  e.val_recall1 = c.at("recall@1", i);
  e.tuples = int64_t(c.at("tuples", i));
  e.skipped = int64_t(c.at("skipped", i));
  e.learning_rate = c.at("learning_rate", i);
  e.seconds = c.at("seconds", i);
  // Curves written before the epoch's time was broken down have no such series.
  e.seconds_cache = c.at_or("seconds_cache", i, 0);
  e.seconds_mining = c.at_or("seconds_mining", i, 0);
  e.seconds_steps = c.at_or("seconds_steps", i, 0);
  e.seconds_decode_wait = c.at_or("seconds_decode_wait", i, 0);
  e.seconds_validation = c.at_or("seconds_validation", i, 0);
  return e;
}

nlohmann::ordered_json tuples_to_json(const std::vector<Tuple>& tuples) {
  nlohmann::ordered_json j = nlohmann::ordered_json::array();
  for (const Tuple& t : tuples) {
    std::vector<int64_t> row{t.query, t.positive};
    row.insert(row.end(), t.negatives.begin(), t.negatives.end());
    j.push_back(row);
  }
  return j;
}

std::vector<Tuple> tuples_from_json(const nlohmann::json& j) {
  std::vector<Tuple> out;
  for (const auto& row : j) {
    const auto v = row.get<std::vector<int64_t>>();
    if (v.size() < 3) throw StunError("a saved tuple has fewer than three indices");
    out.push_back({v[0], v[1], std::vector<int64_t>(v.begin() + 2, v.end())});
  }
  return out;
}

// One epoch of the teacher (and of MC Dropout and BTL) for the epoch loop:
// refresh the cache and mine tuples, steps over batches of tuples with the
// metric-learning loss (BTL's own), validation recall@1; best.pt by it,
// early stopping after `patience` epochs without a better one.
class TeacherEpochs : public EpochTrainer {
 public:
  TeacherEpochs(const TeacherTrainOptions& opt, PlaceDataset& train, const PlaceDataset& val,
                PlaceNet& net, TupleMiner& miner, TeacherTrainResult& result, TeacherLoss loss_kind,
                double margin, bool btl, std::string pretrained_record)
      : opt_(opt),
        train_(train),
        val_(val),
        net_(net),
        miner_(miner),
        result_(result),
        loss_kind_(loss_kind),
        pretrained_record_(std::move(pretrained_record)) {
    eo_.input_size = opt.preset.input_size;
    eo_.batch = 64;
    // Each image decoded once for the whole run: the cache refresh, the
    // batches and validation then read it from memory.
    eo_.images = std::make_shared<ImageCache>();
    spec_.loss = loss_kind;
    spec_.margin = margin;
    spec_.btl = btl;
    spec_.negatives_per_tuple = opt.preset.negatives_per_tuple;
  }

  // The sidecar's settings and selection state, as every checkpoint records them.
  nlohmann::ordered_json sidecar(int epoch, double lr) const {
    nlohmann::ordered_json j;
    j["preset"] = to_json(opt_.preset);
    j["seed"] = opt_.seed;
    j["pretrained"] = pretrained_record_;
    if (spec_.btl) j["variance_init"] = kBtlVarianceInit;
    j["epoch"] = epoch;
    j["learning_rate"] = lr;
    j["epochs_since_best"] = since_best_;
    j["best_epoch"] = result_.best_epoch;
    j["best_recall@1"] = result_.best_recall1;
    return j;
  }

  void restore(const nlohmann::json& s) {
    since_best_ = s.at("epochs_since_best").get<int>();
    result_.best_epoch = s.at("best_epoch").get<int>();
    result_.best_recall1 = s.at("best_recall@1").get<double>();
    miner_.set_remembered(s.at("remembered_negatives").get<std::vector<std::vector<int64_t>>>());
  }

  int64_t begin_epoch(int epoch, const nlohmann::json& partial, const JobContext& ctx) override {
    mined_ = {};
    current_ = -1;
    cache_seconds_ = mining_seconds_ = decode_wait_seconds_ = 0;
    rng_ = std::mt19937_64(opt_.seed * 1000003ULL + uint64_t(epoch));
    if (!partial.is_null()) {
      // An interrupted epoch: its tuples, shuffled order and random state as saved.
      try {
        mined_.tuples = tuples_from_json(partial.at("tuples"));
        mined_.skipped = partial.at("skipped").get<int64_t>();
        std::istringstream(partial.at("rng").get<std::string>()) >> rng_;
        miner_.set_remembered(
            partial.at("remembered_negatives").get<std::vector<std::vector<int64_t>>>());
      } catch (const nlohmann::json::exception& e) {
        throw StunError(sidecar_path(opt_.out_dir / "last.pt").string() +
                        ": cannot resume the interrupted epoch: " + e.what());
      }
    } else {
      // The cache refresh and mining.
      auto t0 = std::chrono::steady_clock::now();
      const Embeddings db =
          embed_images_shared(net_, train_.db_root, train_.db_images, eo_, "cache database", ctx);
      const Embeddings qe =
          embed_images_shared(net_, train_.q_root, train_.q_images, eo_, "cache queries", ctx);
      cache_seconds_ = seconds_since(t0);
      t0 = std::chrono::steady_clock::now();
      mined_ = miner_.mine(db.mu, qe.mu, epoch, ctx);
      mining_seconds_ = seconds_since(t0);
      std::shuffle(mined_.tuples.begin(), mined_.tuples.end(), rng_);
      if (opt_.preset.tuples_per_epoch > 0 &&
          int64_t(mined_.tuples.size()) > opt_.preset.tuples_per_epoch) {
        mined_.tuples.resize(size_t(opt_.preset.tuples_per_epoch));
      }
      if (opt_.max_steps_per_epoch > 0) {
        mined_.tuples.resize(std::min(mined_.tuples.size(),
                                      size_t(opt_.max_steps_per_epoch * opt_.preset.batch_size)));
      }
    }
    net_->train();
    return int64_t(mined_.tuples.size());
  }

  int64_t batch_size() const override { return opt_.preset.batch_size; }

  // A prefetch in flight uses this object: it must end first (the pool's
  // futures, unlike std::async's, do not wait when destroyed).
  ~TeacherEpochs() override {
    if (next_.valid()) next_.wait();
  }

  void start_batches(int64_t first) override {
    if (next_.valid()) next_.wait();
    next_ = load(first);
  }

  torch::Tensor batch_loss(int64_t b0) override {
    const int64_t nt = int64_t(mined_.tuples.size());
    const int64_t nb = std::min(nt, b0 + batch_size()) - b0;
    const auto t0 = std::chrono::steady_clock::now();
    const auto [qimg, dimg] = next_.get();
    decode_wait_seconds_ += seconds_since(t0);
    current_ = b0;
    rng_before_current_ = rng_before_batch_;
    if (b0 + batch_size() < nt) next_ = load(b0 + batch_size());
    // This rank's share of the batch's tuples (all of them in one process).
    const Share mine = World::get().share(b0, b0 + nb);
    if (mine.size() == 0) {
      const PlaceOutput q = net_->forward(to_compute(qimg));
      const PlaceOutput d = net_->forward(to_compute(dimg));
      return empty_share_loss({q.mu, q.s, d.mu, d.s});
    }
    std::vector<int64_t> negatives(static_cast<size_t>(mine.size()));
    for (int64_t t = 0; t < mine.size(); ++t)
      negatives[size_t(t)] = int64_t(mined_.tuples[size_t(mine.begin + t)].negatives.size());
    const torch::Tensor loss =
        tuple_batch_loss(net_, to_compute(qimg), to_compute(dimg), negatives, spec_);
    return mine.size() == nb ? loss : loss * share_weight(mine.size(), nb);
  }

  void validate(const JobContext& ctx) override {
    val_recall1_ = validation_recall1(net_, val_, eo_, ctx);
  }

  nlohmann::ordered_json interrupted(int64_t b0) override {
    // --resume continues at batch b0 with the same tuples, order and random
    // state: the state before b0's names were drawn, or (at validation) now.
    if (next_.valid()) next_.wait();  // the prefetch may be drawing from rng
    // b0 is the batch being computed when a rank failed mid-step, or the
    // next one (already loaded) when a stop came between steps.
    std::ostringstream rng_state;
    if (b0 >= int64_t(mined_.tuples.size()))
      rng_state << rng_;
    else
      rng_state << (b0 == current_ ? rng_before_current_ : rng_before_batch_);
    nlohmann::ordered_json p;
    p["skipped"] = mined_.skipped;
    p["rng"] = rng_state.str();
    p["remembered_negatives"] = miner_.remembered();
    p["tuples"] = tuples_to_json(mined_.tuples);
    return p;
  }

  std::vector<std::pair<std::string, double>> record(const EpochTotals& t) override {
    rec_ = {};
    rec_.epoch = t.epoch;
    rec_.loss = t.loss;
    rec_.tuples = t.items;
    rec_.seconds_cache = cache_seconds_;
    rec_.seconds_mining = mining_seconds_;
    rec_.seconds_steps = t.steps_seconds;
    rec_.seconds_decode_wait = decode_wait_seconds_;
    rec_.seconds_validation = t.validation_seconds;
    rec_.skipped = mined_.skipped;
    rec_.learning_rate = t.learning_rate;
    rec_.val_recall1 = val_recall1_;
    rec_.seconds = t.seconds;
    result_.epochs.push_back(rec_);
    return curve_row(rec_);
  }

  EpochVerdict verdict(const EpochTotals& t, const EpochCurves&) override {
    EpochVerdict v;
    v.improved = rec_.val_recall1 > result_.best_recall1;
    if (v.improved) {
      result_.best_recall1 = rec_.val_recall1;
      result_.best_epoch = t.epoch;
      since_best_ = 0;
    } else {
      ++since_best_;
    }
    v.sidecar = sidecar(t.epoch, t.learning_rate);
    v.sidecar["metrics"] = {{"val_recall@1", rec_.val_recall1}, {"loss", rec_.loss}};
    v.resume = {{"remembered_negatives", miner_.remembered()}};
    v.stop = since_best_ >= opt_.preset.early_stopping_patience;
    result_.stopped_early = v.stop;
    return v;
  }

  void epoch_saved() override {
    if (opt_.on_epoch) opt_.on_epoch(rec_);
  }

 private:
  using Batch = std::pair<torch::Tensor, torch::Tensor>;

  // The image names of the batch starting at tuple t0 (draws the quadruplet
  // second negatives from rng, in batch order).
  std::pair<std::vector<std::string>, std::vector<std::string>> batch_names(int64_t t0) {
    const int64_t bs = batch_size(), nt = int64_t(mined_.tuples.size());
    const int64_t max_neg = opt_.preset.negatives_per_tuple;
    std::pair<std::vector<std::string>, std::vector<std::string>> names;  // queries, database
    for (int64_t t = t0; t < std::min(nt, t0 + bs); ++t) {
      const Tuple& tu = mined_.tuples[size_t(t)];
      names.first.push_back(train_.q_images[size_t(tu.query)]);
      names.second.push_back(train_.db_images[size_t(tu.positive)]);
      for (int64_t n = 0; n < max_neg; ++n) {
        const int64_t idx =
            tu.negatives[size_t(std::min<int64_t>(n, int64_t(tu.negatives.size()) - 1))];
        names.second.push_back(train_.db_images[size_t(idx)]);
      }
      if (loss_kind_ == TeacherLoss::kQuadruplet)
        names.second.push_back(train_.db_images[size_t(second_negative(train_, tu, rng_))]);
    }
    return names;
  }

  // Images of the next batch decode while the current one trains. The RNG
  // state before a batch's names were drawn is what an interrupt saves.
  // Every rank draws the whole batch's names (the random state stays the
  // same on all) and decodes its own share of the tuples.
  std::future<Batch> load(int64_t t0) {
    rng_before_batch_ = rng_;
    auto names = batch_names(t0);
    const int64_t nb = int64_t(names.first.size());
    const Share mine = World::get().share(0, nb);
    if (mine.size() != nb) {
      const int64_t per = nb > 0 ? int64_t(names.second.size()) / nb : 0;
      names.first = {names.first.begin() + mine.begin, names.first.begin() + mine.end};
      names.second = {names.second.begin() + mine.begin * per,
                      names.second.begin() + mine.end * per};
    }
    return WorkerThreads::shared().run([this, names = std::move(names)] {
      return Batch{load_images_or_none(train_.q_root, names.first),
                   load_images_or_none(train_.db_root, names.second)};
    });
  }

  // A batch of no images (an empty share) is [0, 3, S, S].
  torch::Tensor load_images_or_none(const fs::path& root, const std::vector<std::string>& names) {
    if (names.empty()) return torch::zeros({0, 3, eo_.input_size, eo_.input_size});
    return load_image_batch(root, names, eo_);
  }

  const TeacherTrainOptions& opt_;
  PlaceDataset& train_;
  const PlaceDataset& val_;
  PlaceNet& net_;
  TupleMiner& miner_;
  TeacherTrainResult& result_;
  const TeacherLoss loss_kind_;
  TupleBatchSpec spec_;
  const std::string pretrained_record_;
  EmbedOptions eo_;
  int since_best_ = 0;
  MinedEpoch mined_;
  std::mt19937_64 rng_, rng_before_batch_, rng_before_current_;
  int64_t current_ = -1;  // the batch batch_loss computes
  std::future<Batch> next_;
  double val_recall1_ = 0;
  double cache_seconds_ = 0, mining_seconds_ = 0, decode_wait_seconds_ = 0;
  EpochRecord rec_;
};

// BTL's variance head starts as the released BTL baseline's does (zero
// weights, bias softplus^-1(1e-3)): every image at v = 1e-3, so the spread
// of the distance difference is small against the squared distances and the
// loss acts on the means like a probit triplet loss; the variance then
// learns per image. With
// PyTorch's default initialisation v starts near softplus(0) = 0.69 for every
// image, 180x the prior 1/D at D = 256; the spread of the distance difference
// is then about 40 against squared distances of at most 4, the means get
// about 1/40 of a triplet gradient while the D (v_p - v_n) term drives the
// backbone through the head (docs/results/btl.md measures both starts).
constexpr double kBtlInitialVariance = 1e-3;

void init_btl_variance_head(PlaceNet& net) {
  torch::NoGradGuard no_grad;
  auto* linear = net->var_head[0]->as<torch::nn::Linear>();
  STUN_CHECK(linear, "the variance head starts with a Linear layer");
  linear->weight.zero_();
  linear->bias.fill_(std::log(std::expm1(kBtlInitialVariance)));
}

}  // namespace

TeacherTrainResult train_teacher(const TeacherTrainOptions& opt, const JobContext& ctx) {
  validate(opt.preset);
  if (opt.method != "teacher" && opt.method != "mc_dropout" && opt.method != "btl") {
    throw StunError("unknown training method '" + opt.method +
                    "' (expected teacher, mc_dropout or btl)");
  }
  const bool btl = opt.method == "btl";
  if (opt.method == "mc_dropout" && !(opt.dropout_p > 0 && opt.dropout_p < 1)) {
    throw StunError("MC Dropout needs a dropout probability in (0, 1), got " +
                    std::to_string(opt.dropout_p));
  }
  // BTL mines like a triplet teacher; its own loss has the margin BtlOptions says.
  const TeacherLoss loss_kind = btl ? TeacherLoss::kTriplet : teacher_loss_from_string(opt.loss);
  const double margin = opt.preset.margin > 0 ? opt.preset.margin : default_margin(loss_kind);
  PlaceDataset train = opt.train, val = opt.val;
  check_training_split(train, "training");
  check_training_split(val, "validation");
  const TrainingRun run(opt.out_dir, opt.method == "teacher" ? "train-teacher" : "train-baseline");
  TeacherTrainResult result;
  result.bad_images = handle_bad_images(train, val, opt.skip_bad_images, opt.out_dir, ctx);

  ModelInfo info;
  info.net.arch = backbone_arch_from_string(opt.preset.backbone);
  info.net.has_variance = false;
  info.input_size = opt.preset.input_size;
  info.kind = opt.method;
  info.loss = btl ? "btl" : opt.loss;
  if (opt.method == "mc_dropout") info.net.dropout_p = opt.dropout_p;
  if (btl) {
    info.net.has_variance = true;
    info.net.variance_dim = 1;
    info.net.variance_activation = VarianceActivation::kSoftplus;
  }

  PlaceNet net =
      initial_net(info.net, opt.seed, opt.resume ? fs::path() : opt.pretrained, info.input_size);
  if (btl && !opt.resume) init_btl_variance_head(net);
  MiningConfig mc;
  mc.random_negatives = opt.preset.mining_random_negatives;
  mc.nearest_negatives = opt.preset.mining_nearest;
  mc.negatives_per_tuple = opt.preset.negatives_per_tuple;
  mc.margin = margin;
  mc.contrastive = loss_kind == TeacherLoss::kContrastive;
  mc.seed = opt.seed;
  TupleMiner miner(train, mc);
  // Where the weights started, for a student that starts there too.
  TeacherEpochs epochs(opt, train, val, net, miner, result, loss_kind, margin, btl,
                       opt.pretrained.empty() ? "" : fs::absolute(opt.pretrained).string());

  const EpochLoop loop(
      run, {opt.preset.epochs, opt.preset.lr_decay, opt.preset.weight_decay, "next_tuple"});
  EpochStart start;
  start.learning_rate = opt.preset.learning_rate;
  // What last.pt's sidecar records before the first epoch ends.
  start.last_sidecar = epochs.sidecar(-1, start.learning_rate / opt.preset.lr_decay);
  start.last_sidecar["curves"] = start.curves.to_json();
  start.last_sidecar["remembered_negatives"] = miner.remembered();
  if (opt.resume) {
    ResumePoint r = loop.resume([&](const nlohmann::json& s) { epochs.restore(s); });
    net = r.last.net;
    start = std::move(r.start);
    for (size_t i = 0; i < start.curves.size(); ++i)
      result.epochs.push_back(record_from(start.curves, i));
  }
  loop.run(epochs, net, info, std::move(start), ctx);
  result.best_checkpoint = run.best();
  result.last_checkpoint = run.last();
  return result;
}

}  // namespace stun
