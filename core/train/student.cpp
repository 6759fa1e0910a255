#include "core/train/student.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <future>
#include <numeric>
#include <random>

#include "core/eval/evaluation.h"
#include "core/eval/knn.h"
#include "core/eval/positives.h"
#include "core/eval/uncertainty.h"
#include "core/model/losses.h"
#include "core/train/embed.h"
#include "core/train/epoch_selection.h"
#include "core/train/model_file.h"
#include "core/train/training_run.h"
#include "core/util/error.h"

namespace stun {
namespace fs = std::filesystem;
namespace {

struct ValResult {
  double recall1 = 0, ece = 0, mean = 0, min = 0, max = 0, spread = 0;
};

ValResult validate_student(PlaceNet& net, const PlaceDataset& val, const EmbedOptions& eo,
                           const JobContext& ctx) {
  const Embeddings db = embed_images(net, val.db_root, val.db_images, eo, "val database", ctx);
  const Embeddings q = embed_images(net, val.q_root, val.q_images, eo, "val queries", ctx);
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
          {"seconds", e.seconds}};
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
  PlaceNet net(info.net);
  EpochCurves curves;
  int start_epoch = 0;
  double lr = opt.preset.student_learning_rate;
  // What every sidecar records; --resume reads it back from last.pt's.
  auto settings = [&] {
    nlohmann::ordered_json j;
    j["preset"] = to_json(opt.preset);
    j["teacher"] = fs::absolute(opt.teacher).string();
    j["student_loss"] = to_string(form);
    j["init"] = result.init;
    j["variance_init"] = opt.variance_init;
    j["select_by"] = opt.select_by;
    j["seed"] = opt.seed;
    return j;
  };
  nlohmann::ordered_json last_side;
  nlohmann::json partial;
  if (opt.resume) {
    LoadedModel lm = run.load_last();
    net = lm.net;
    try {
      const auto& s = lm.info.sidecar;
      start_epoch = s.at("epoch").get<int>() + 1;
      lr = s.at("learning_rate").get<double>() * opt.preset.lr_decay;
      result.init = s.at("init").get<std::string>();
      selector = EpochSelector::from_json(s.at("selection"), sidecar_path(run.last()).string());
      result.best_epoch = selector.best();
      curves = EpochCurves::from_json(s.at("curves"), run.last().string());
      for (size_t i = 0; i < curves.size(); ++i) result.epochs.push_back(record_from(curves, i));
      if (s.contains("partial")) {
        partial = s.at("partial");
        start_epoch = partial.at("epoch").get<int>();
        lr = partial.at("learning_rate").get<double>();
      }
      last_side = s;
      last_side.erase("partial");
    } catch (const nlohmann::json::exception& e) {
      throw StunError(sidecar_path(run.last()).string() + ": cannot resume: " + e.what());
    }
  } else {
    result.init = start_student(net, teacher, opt);
    init_variance_head(net, opt.variance_init);
    last_side = settings();
    last_side["epoch"] = -1;
    last_side["learning_rate"] = lr / opt.preset.lr_decay;
    last_side["selection"] = selector.to_json();
    last_side["curves"] = curves.to_json();
  }
  torch::optim::Adam optimizer(trainable_parameters(*net),
                               torch::optim::AdamOptions(lr).weight_decay(opt.preset.weight_decay));
  if (opt.resume) run.load_optimizer(optimizer);
  set_learning_rate(optimizer, lr);

  // Every training image, database then queries, as (root, name).
  std::vector<std::pair<bool, std::string>> images;  // true: query
  for (const auto& n : train.db_images) images.push_back({false, n});
  for (const auto& n : train.q_images) images.push_back({true, n});
  EmbedOptions eo;
  eo.input_size = info.input_size;
  eo.batch = 64;
  // The frozen teacher's mu_T of every training image, once: it does not
  // change between epochs (eval mode, no augmentation). Rows as `images`.
  torch::Tensor teacher_mu;
  {
    const Embeddings tdb =
        embed_images(teacher.net, train.db_root, train.db_images, eo, "teacher database", ctx);
    const Embeddings tq =
        embed_images(teacher.net, train.q_root, train.q_images, eo, "teacher queries", ctx);
    auto view = [](const MatrixF& m) {
      return torch::from_blob(const_cast<float*>(m.data.data()), {m.rows, m.cols}, torch::kFloat);
    };
    teacher_mu = torch::cat({view(tdb.mu), view(tq.mu)}, 0);  // a copy that owns its memory
  }
  for (int epoch = start_epoch; epoch < opt.preset.student_epochs; ++epoch) {
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<size_t> order(images.size());
    std::iota(order.begin(), order.end(), size_t(0));
    std::mt19937_64 rng(opt.seed * 1000003ULL + uint64_t(epoch));
    std::shuffle(order.begin(), order.end(), rng);
    const int64_t bs = opt.preset.student_batch_size;
    int64_t n = int64_t(order.size());
    if (opt.max_steps_per_epoch > 0) n = std::min(n, opt.max_steps_per_epoch * bs);
    double loss_sum = 0, seconds_before = 0;
    int64_t steps = 0, b0 = 0;
    if (!partial.is_null()) {
      try {
        b0 = partial.at("next_image").get<int64_t>();
        steps = partial.at("steps").get<int64_t>();
        loss_sum = partial.at("loss_sum").get<double>();
        seconds_before = partial.at("seconds").get<double>();
      } catch (const nlohmann::json::exception& e) {
        throw StunError(sidecar_path(run.last()).string() +
                        ": cannot resume the interrupted epoch: " + e.what());
      }
      partial = nullptr;
    }
    net->train();
    const std::string stage =
        "epoch " + std::to_string(epoch + 1) + "/" + std::to_string(opt.preset.student_epochs);
    ValResult v;
    try {
      // The next batch decodes while the current one trains; its rows of
      // the teacher's embeddings (database images first, as in the batch).
      auto load = [&](int64_t i0) {
        std::vector<std::string> db_names, q_names;
        std::vector<int64_t> db_rows, q_rows;
        for (int64_t i = i0; i < std::min(n, i0 + bs); ++i) {
          const size_t k = order[size_t(i)];
          const auto& [is_q, name] = images[k];
          (is_q ? q_names : db_names).push_back(name);
          (is_q ? q_rows : db_rows).push_back(int64_t(k));
        }
        db_rows.insert(db_rows.end(), q_rows.begin(), q_rows.end());
        return std::async(std::launch::async, [&train, &eo, db = std::move(db_names),
                                               q = std::move(q_names), rows = std::move(db_rows)] {
          std::vector<torch::Tensor> parts;
          if (!db.empty()) parts.push_back(load_image_batch(train.db_root, db, eo));
          if (!q.empty()) parts.push_back(load_image_batch(train.q_root, q, eo));
          return std::pair{torch::cat(parts, 0), torch::tensor(rows, torch::kInt64)};
        });
      };
      std::future<std::pair<torch::Tensor, torch::Tensor>> next;
      if (b0 < n) next = load(b0);
      for (; b0 < n; b0 += bs) {
        ctx.check_stop();
        ctx.report(stage, double(b0), double(n),
                   steps > 0 ? "loss " + format_loss(loss_sum / double(steps)) : "");
        const auto [x, rows] = next.get();
        if (b0 + bs < n) next = load(b0 + bs);
        const torch::Tensor mu_t = teacher_mu.index_select(0, rows);
        const PlaceOutput o = net->forward(x);
        const torch::Tensor loss = student_loss(form, o.mu, mu_t, o.s, teacher_loss);
        optimizer.zero_grad();
        loss.backward();
        optimizer.step();
        loss_sum += loss.item<double>();
        ++steps;
      }
      v = validate_student(net, val, eo, ctx);
    } catch (const Cancelled&) {
      nlohmann::ordered_json p;
      p["epoch"] = epoch;
      p["learning_rate"] = lr;
      p["next_image"] = b0;
      p["steps"] = steps;
      p["loss_sum"] = loss_sum;
      p["seconds"] = seconds_before +
                     std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      run.save_partial(net, info, optimizer, last_side, p);
      throw;
    }
    StudentEpoch rec;
    rec.epoch = epoch;
    rec.loss = steps > 0 ? loss_sum / double(steps) : 0.0;
    rec.learning_rate = lr;
    rec.val_recall1 = v.recall1;
    rec.val_ece_r1 = v.ece;
    rec.sigma_sq_mean = v.mean;
    rec.sigma_sq_min = v.min;
    rec.sigma_sq_max = v.max;
    rec.spread = v.spread;
    rec.seconds = seconds_before +
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    result.epochs.push_back(rec);
    curves.add(curve_row(rec));
    const EpochSelector::Decision d = selector.add({epoch, rec.val_recall1, rec.val_ece_r1});
    result.best_epoch = d.best;
    nlohmann::ordered_json extra = settings();
    extra["epoch"] = epoch;
    extra["learning_rate"] = lr;
    extra["selection"] = selector.to_json();
    extra["metrics"] = {{"val_recall@1", rec.val_recall1},
                        {"val_ece_recall@1", rec.val_ece_r1},
                        {"val_uncertainty_spread", rec.spread},
                        {"loss", rec.loss}};
    const std::string warning = collapse_warning(rec.spread, opt.collapse_spread);
    if (!warning.empty()) extra["warning"] = warning;
    // Candidates first, so best.pt is always a copy of a kept epoch.
    if (d.keep) {
      nlohmann::ordered_json side = extra;
      side["curves"] = curves.to_json();
      run.save_candidate(net, info, epoch, side);
    }
    if (d.best_changed) run.promote_candidate(d.best);
    for (int e : d.dropped) run.drop_candidate(e);
    run.save_epoch(net, info, optimizer, extra, {}, false, curves);
    last_side = extra;
    last_side["curves"] = curves.to_json();
    if (opt.on_epoch) opt.on_epoch(rec);
    lr *= opt.preset.lr_decay;
    set_learning_rate(optimizer, lr);
  }
  for (const StudentEpoch& e : result.epochs) {
    if (e.epoch == result.best_epoch)
      result.warning = collapse_warning(e.spread, opt.collapse_spread);
  }
  result.best_checkpoint = run.best();
  result.last_checkpoint = run.last();
  return result;
}

}  // namespace stun
