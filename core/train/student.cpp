#include "core/train/student.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <future>
#include <numeric>
#include <random>

#include "core/dist/world.h"
#include "core/eval/evaluation.h"
#include "core/eval/knn.h"
#include "core/eval/positives.h"
#include "core/eval/uncertainty.h"
#include "core/model/device.h"
#include "core/model/losses.h"
#include "core/train/embed.h"
#include "core/train/epoch_loop.h"
#include "core/train/epoch_selection.h"
#include "core/train/model_file.h"
#include "core/train/steps.h"
#include "core/train/training_run.h"
#include "core/train/worker_threads.h"
#include "core/util/error.h"

namespace stun {
namespace fs = std::filesystem;
namespace {

struct ValResult {
  double recall1 = 0, ece = 0, mean = 0, min = 0, max = 0, spread = 0;
};

ValResult validate_student(PlaceNet& net, const PlaceDataset& val, const EmbedOptions& eo,
                           const JobContext& ctx) {
  const Embeddings db =
      embed_images_shared(net, val.db_root, val.db_images, eo, "val database", ctx);
  const Embeddings q = embed_images_shared(net, val.q_root, val.q_images, eo, "val queries", ctx);
  const Positives p = positives_within_radius(val.utm_db, val.utm_q, val.stun_radius());
  KnnOptions ko;
  ko.k = 10;
  EvalOptions opt;
  const MethodEvaluation e = evaluate_method(knn_search(db.mu, q.mu, ko), p, &q.sigma_sq, opt);
  ValResult r;
  r.recall1 = e.recall.at(1);
  r.ece = e.calibration.find({MetricSpec::Kind::Recall, 1})->ece;
  const auto [lo, hi] = std::minmax_element(q.sigma_sq.data.begin(), q.sigma_sq.data.end());
  r.min = *lo;
  r.max = *hi;
  r.mean = std::accumulate(q.sigma_sq.data.begin(), q.sigma_sq.data.end(), 0.0) /
           double(std::max<size_t>(1, q.sigma_sq.data.size()));
  r.spread = uncertainty_spread(scalar_uncertainty(q.sigma_sq));
  return r;
}

std::vector<std::pair<std::string, double>> curve_row(const StudentEpoch& e) {
  return {{"epoch", e.epoch},
          {"loss", e.loss},
          {"recall@1", e.val_recall1},
          {"ece_recall@1", e.val_ece_r1},
          {"sigma_sq_mean", e.sigma_sq_mean},
          {"sigma_sq_min", e.sigma_sq_min},
          {"sigma_sq_max", e.sigma_sq_max},
          {"uncertainty_spread", e.spread},
          {"learning_rate", e.learning_rate},
          {"seconds", e.seconds},
          {"seconds_steps", e.seconds_steps},
          {"seconds_validation", e.seconds_validation}};
}

StudentEpoch record_from(const EpochCurves& c, size_t i) {
  StudentEpoch e;
  e.epoch = int(c.at("epoch", i));
  e.loss = c.at("loss", i);
  e.val_recall1 = c.at("recall@1", i);
  e.val_ece_r1 = c.at("ece_recall@1", i);
  e.sigma_sq_mean = c.at("sigma_sq_mean", i);
  e.sigma_sq_min = c.at("sigma_sq_min", i);
  e.sigma_sq_max = c.at("sigma_sq_max", i);
  e.spread = c.at("uncertainty_spread", i);
  e.learning_rate = c.at("learning_rate", i);
  e.seconds = c.at("seconds", i);
  // Curves written before the epoch's time was broken down have no such series.
  e.seconds_steps = c.at_or("seconds_steps", i, 0);
  e.seconds_validation = c.at_or("seconds_validation", i, 0);
  return e;
}

// The variance head's starting point. With PyTorch's default Linear init the
// head starts at s = sigmoid(~0) = 0.5, where the released loss's shift
// clamp(10 s + 0.2, 0, 1) is saturated: no gradient reaches the head and
// the variance never trains (seen on the CPU presets: ECE_r@1 stuck at
// 0.65-0.71). Starting the bias at logit(0.04) puts s' = 0.6 inside the
// clamp's linear range, for every loss form; the weights keep their
// default initialisation, so images still start with distinct variances.
constexpr double kInitialVariance = 0.04;

void init_variance_head(PlaceNet& net, const std::string& how) {
  if (how == "pytorch") return;
  if (net->options().variance_activation != VarianceActivation::kSigmoid) return;
  torch::NoGradGuard no_grad;
  auto* linear = net->var_head[0]->as<torch::nn::Linear>();
  STUN_CHECK(linear, "the variance head starts with a Linear layer");
  linear->bias.fill_(std::log(kInitialVariance / (1 - kInitialVariance)));
}

// The weights the student starts from (StudentTrainOptions::init), loaded
// into `net` but for its variance head; returns them in words for the
// sidecar and the CLI.
std::string start_student(PlaceNet& net, LoadedModel& teacher, const StudentTrainOptions& opt) {
  if (opt.init == "trained-teacher") {
    assign_all_but_variance_head(net, teacher.net, opt.teacher.string());
    return "the trained teacher " + fs::absolute(opt.teacher).string();
  }
  const auto& side = teacher.info.sidecar;
  fs::path pretrained = opt.pretrained;
  if (pretrained.empty() && side.contains("pretrained") && side["pretrained"].is_string())
    pretrained = side["pretrained"].get<std::string>();
  if (!pretrained.empty()) {
    if (!fs::exists(pretrained)) {
      throw StunError(pretrained.string() + ": the teacher started from these weights (" +
                      sidecar_path(opt.teacher).string() +
                      "), but the file is gone; give it with --pretrained");
    }
    load_pretrained(net, pretrained, teacher.info.input_size);
    return "the teacher's initial weights " + fs::absolute(pretrained).string();
  }
  const bool recorded = side.contains("seed") && side["seed"].is_number_unsigned();
  const uint64_t seed = recorded ? side["seed"].get<uint64_t>() : opt.seed;
  PlaceNet start = initial_net(teacher.info.net, seed, {}, teacher.info.input_size);
  assign_all_but_variance_head(net, start, "the teacher's initialisation");
  return "the teacher's random initialisation (seed " + std::to_string(seed) +
         (recorded ? "" : ", the student's: the teacher records none") + ")";
}

}  // namespace

std::string collapse_warning(double spread, double threshold) {
  if (!(spread < threshold)) return "";
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "the uncertainty collapsed: on the validation queries ln(p90/p10) of sigma^2 is "
                "%.2g, below %.2g; their ranking by it is close to arbitrary",
                spread, threshold);
  return buf;
}

namespace {

// One epoch of the STUN student for the epoch loop: every training image
// (database and queries) in a seeded order, the student loss against the
// frozen teacher's mu_T, validation recall@1, ECE_r@1 and the uncertainty's
// spread; the epoch kept by the EpochSelector, its candidates saved.
class StudentEpochs : public EpochTrainer {
 public:
  StudentEpochs(const StudentTrainOptions& opt, const PlaceDataset& train, const PlaceDataset& val,
                PlaceNet& net, const ModelInfo& info, const TrainingRun& run,
                EpochSelector& selector, StudentTrainResult& result, StudentLossForm form,
                TeacherLoss teacher_loss)
      : opt_(opt),
        train_(train),
        val_set_(val),
        net_(net),
        info_(info),
        run_(run),
        selector_(selector),
        result_(result),
        form_(form),
        teacher_loss_(teacher_loss) {
    for (const auto& n : train.db_images) images_.emplace_back(false, n);
    for (const auto& n : train.q_images) images_.emplace_back(true, n);
    eo_.input_size = info.input_size;
    eo_.batch = 64;
    eo_.images = std::make_shared<ImageCache>();  // each image decoded once for the run
  }

  // What every sidecar records; --resume reads it back from last.pt's.
  nlohmann::ordered_json settings() const {
    nlohmann::ordered_json j;
    j["preset"] = to_json(opt_.preset);
    j["teacher"] = fs::absolute(opt_.teacher).string();
    j["student_loss"] = to_string(form_);
    j["init"] = result_.init;
    j["variance_init"] = opt_.variance_init;
    j["select_by"] = opt_.select_by;
    j["seed"] = opt_.seed;
    return j;
  }

  // The frozen teacher's mu_T of every training image, once: it does not
  // change between epochs (eval mode, no augmentation). Rows as images_.
  void embed_teacher(PlaceNet& teacher, const JobContext& ctx) {
    const Embeddings tdb = embed_images_shared(teacher, train_.db_root, train_.db_images, eo_,
                                               "teacher database", ctx);
    const Embeddings tq =
        embed_images_shared(teacher, train_.q_root, train_.q_images, eo_, "teacher queries", ctx);
    auto view = [](const MatrixF& m) {
      return torch::from_blob(const_cast<float*>(m.data.data()), {m.rows, m.cols}, torch::kFloat);
    };
    // A copy that owns its memory, on the device the student trains on.
    teacher_mu_ = to_compute(torch::cat({view(tdb.mu), view(tq.mu)}, 0));
  }

  int64_t begin_epoch(int epoch, const nlohmann::json&, const JobContext&) override {
    order_.resize(images_.size());
    std::iota(order_.begin(), order_.end(), size_t(0));
    std::mt19937_64 rng(opt_.seed * 1000003ULL + uint64_t(epoch));
    std::shuffle(order_.begin(), order_.end(), rng);
    n_ = int64_t(order_.size());
    if (opt_.max_steps_per_epoch > 0) n_ = std::min(n_, opt_.max_steps_per_epoch * batch_size());
    net_->train();
    return n_;
  }

  int64_t batch_size() const override { return opt_.preset.student_batch_size; }

  // A prefetch in flight uses this object: it must end first (the pool's
  // futures, unlike std::async's, do not wait when destroyed).
  ~StudentEpochs() override {
    if (next_.valid()) next_.wait();
  }

  void start_batches(int64_t first) override {
    if (next_.valid()) next_.wait();
    next_ = load(first);
  }

  torch::Tensor batch_loss(int64_t b0) override {
    const auto [x, rows] = next_.get();
    if (b0 + batch_size() < n_) next_ = load(b0 + batch_size());
    // This rank's share of the batch (all of it in one process).
    const int64_t batch = std::min(n_, b0 + batch_size()) - b0;
    if (x.size(0) == 0) {
      const PlaceOutput o = net_->forward(to_compute(x));
      return empty_share_loss({o.mu, o.s});
    }
    const torch::Tensor mu_t = teacher_mu_.index_select(0, to_compute(rows));
    const torch::Tensor loss = student_batch_loss(net_, to_compute(x), mu_t, form_, teacher_loss_);
    return x.size(0) == batch ? loss : loss * share_weight(x.size(0), batch);
  }

  void validate(const JobContext& ctx) override {
    val_ = validate_student(net_, val_set_, eo_, ctx);
  }

  std::vector<std::pair<std::string, double>> record(const EpochTotals& t) override {
    rec_ = {};
    rec_.epoch = t.epoch;
    rec_.loss = t.loss;
    rec_.learning_rate = t.learning_rate;
    rec_.val_recall1 = val_.recall1;
    rec_.val_ece_r1 = val_.ece;
    rec_.sigma_sq_mean = val_.mean;
    rec_.sigma_sq_min = val_.min;
    rec_.sigma_sq_max = val_.max;
    rec_.spread = val_.spread;
    rec_.seconds = t.seconds;
    rec_.seconds_steps = t.steps_seconds;
    rec_.seconds_validation = t.validation_seconds;
    result_.epochs.push_back(rec_);
    return curve_row(rec_);
  }

  EpochVerdict verdict(const EpochTotals& t, const EpochCurves& curves) override {
    const EpochSelector::Decision d = selector_.add({t.epoch, rec_.val_recall1, rec_.val_ece_r1});
    result_.best_epoch = d.best;
    EpochVerdict v;
    v.sidecar = settings();
    v.sidecar["epoch"] = t.epoch;
    v.sidecar["learning_rate"] = t.learning_rate;
    v.sidecar["selection"] = selector_.to_json();
    v.sidecar["metrics"] = {{"val_recall@1", rec_.val_recall1},
                            {"val_ece_recall@1", rec_.val_ece_r1},
                            {"val_uncertainty_spread", rec_.spread},
                            {"loss", rec_.loss}};
    const std::string warning = collapse_warning(rec_.spread, opt_.collapse_spread);
    if (!warning.empty()) v.sidecar["warning"] = warning;
    // Candidates first, so best.pt is always a copy of a kept epoch.
    if (d.keep) {
      nlohmann::ordered_json side = v.sidecar;
      side["curves"] = curves.to_json();
      run_.save_candidate(net_, info_, t.epoch, side);
    }
    if (d.best_changed) run_.promote_candidate(d.best);
    for (int e : d.dropped) run_.drop_candidate(e);
    return v;
  }

  void epoch_saved() override {
    if (opt_.on_epoch) opt_.on_epoch(rec_);
  }

 private:
  using Batch = std::pair<torch::Tensor, torch::Tensor>;

  // The next batch decodes while the current one trains; its rows of the
  // teacher's embeddings (database images first, as in the batch).
  std::future<Batch> load(int64_t i0) {
    std::vector<std::string> db_names, q_names;
    std::vector<int64_t> db_rows, q_rows;
    const Share mine = World::get().share(i0, std::min(n_, i0 + batch_size()));
    for (int64_t i = mine.begin; i < mine.end; ++i) {
      const size_t k = order_[size_t(i)];
      const auto& [is_q, name] = images_[k];
      (is_q ? q_names : db_names).push_back(name);
      (is_q ? q_rows : db_rows).push_back(int64_t(k));
    }
    db_rows.insert(db_rows.end(), q_rows.begin(), q_rows.end());
    return WorkerThreads::shared().run(
        [this, db = std::move(db_names), q = std::move(q_names), rows = std::move(db_rows)] {
          std::vector<torch::Tensor> parts;
          if (!db.empty()) parts.push_back(load_image_batch(train_.db_root, db, eo_));
          if (!q.empty()) parts.push_back(load_image_batch(train_.q_root, q, eo_));
          if (parts.empty())  // an empty share: a batch of no images
            parts.push_back(torch::zeros({0, 3, eo_.input_size, eo_.input_size}));
          return Batch{torch::cat(parts, 0), torch::tensor(rows, torch::kInt64)};
        });
  }

  const StudentTrainOptions& opt_;
  const PlaceDataset& train_;
  const PlaceDataset& val_set_;
  PlaceNet& net_;
  const ModelInfo& info_;
  const TrainingRun& run_;
  EpochSelector& selector_;
  StudentTrainResult& result_;
  const StudentLossForm form_;
  const TeacherLoss teacher_loss_;
  torch::Tensor teacher_mu_;
  std::vector<std::pair<bool, std::string>> images_;  // every training image; true: query
  EmbedOptions eo_;
  std::vector<size_t> order_;
  int64_t n_ = 0;
  std::future<Batch> next_;
  ValResult val_;
  StudentEpoch rec_;
};

}  // namespace

StudentTrainResult train_student(const StudentTrainOptions& opt, const JobContext& ctx) {
  validate(opt.preset);
  const StudentLossForm form = student_loss_form_from_string(opt.loss_form);
  EpochSelector selector(opt.select_by, opt.recall_tolerance);
  if (opt.init != "initial" && opt.init != "trained-teacher")
    throw StunError("--init must be 'initial' or 'trained-teacher', got '" + opt.init + "'");
  if (opt.variance_init != "inside-clamp" && opt.variance_init != "pytorch") {
    throw StunError("--variance-init must be 'inside-clamp' or 'pytorch', got '" +
                    opt.variance_init + "'");
  }
  PlaceDataset train = opt.train, val = opt.val;
  check_training_split(train, "training");
  check_training_split(val, "validation");
  const TrainingRun run(opt.out_dir, "train-student");
  StudentTrainResult result;

  LoadedModel teacher = load_model(opt.teacher, opt.preset.input_size);
  trainable_net(teacher, opt.teacher.string());
  if (teacher.net->has_variance()) {
    throw StunError(opt.teacher.string() +
                    ": is a student (it has a variance head), not a teacher");
  }
  teacher.net->eval();
  for (auto& p : teacher.net->parameters()) p.set_requires_grad(false);
  const TeacherLoss teacher_loss = teacher.info.loss.empty()
                                       ? TeacherLoss::kTriplet
                                       : teacher_loss_from_string(teacher.info.loss);
  result.bad_images = handle_bad_images(train, val, opt.skip_bad_images, opt.out_dir, ctx);

  ModelInfo info;
  info.net = teacher.info.net;
  info.net.has_variance = true;
  if (form == StudentLossForm::kGaussianNll)
    info.net.variance_activation = VarianceActivation::kIdentity;
  info.input_size = teacher.info.input_size;
  info.kind = "stun";
  info.loss = to_string(teacher_loss);

  torch::manual_seed(opt.seed);
  PlaceNet net(info.net);  // EpochLoop::run moves it to the compute device
  StudentEpochs epochs(opt, train, val, net, info, run, selector, result, form, teacher_loss);
  const EpochLoop loop(
      run, {opt.preset.student_epochs, opt.preset.lr_decay, opt.preset.weight_decay, "next_image"});
  EpochStart start;
  start.learning_rate = opt.preset.student_learning_rate;
  if (opt.resume) {
    ResumePoint r = loop.resume([&](const nlohmann::json& s) {
      result.init = s.at("init").get<std::string>();
      selector = EpochSelector::from_json(s.at("selection"), sidecar_path(run.last()).string());
      result.best_epoch = selector.best();
    });
    net = r.last.net;
    start = std::move(r.start);
    for (size_t i = 0; i < start.curves.size(); ++i)
      result.epochs.push_back(record_from(start.curves, i));
  } else {
    result.init = start_student(net, teacher, opt);
    init_variance_head(net, opt.variance_init);
    start.last_sidecar = epochs.settings();
    start.last_sidecar["epoch"] = -1;
    start.last_sidecar["learning_rate"] = start.learning_rate / opt.preset.lr_decay;
    start.last_sidecar["selection"] = selector.to_json();
    start.last_sidecar["curves"] = start.curves.to_json();
  }
  epochs.embed_teacher(teacher.net, ctx);
  loop.run(epochs, net, info, std::move(start), ctx);
  for (const StudentEpoch& e : result.epochs) {
    if (e.epoch == result.best_epoch)
      result.warning = collapse_warning(e.spread, opt.collapse_spread);
  }
  result.best_checkpoint = run.best();
  result.last_checkpoint = run.last();
  return result;
}

}  // namespace stun
