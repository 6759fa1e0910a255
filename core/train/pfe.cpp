#include "core/train/pfe.h"

#include <algorithm>
#include <chrono>
#include <numeric>
#include <random>

#include "core/eval/positives.h"
#include "core/model/baseline_losses.h"
#include "core/train/embed.h"
#include "core/train/model_file.h"
#include "core/train/training_run.h"
#include "core/util/error.h"

namespace stun {
namespace fs = std::filesystem;
namespace {

// GeM features [N, D] of root/name for every name (the frozen backbone, eval mode).
torch::Tensor features_of(PlaceNet& net, const fs::path& root,
                          const std::vector<std::string>& names, const EmbedOptions& eo,
                          const std::string& stage, const JobContext& ctx) {
  std::vector<torch::Tensor> parts;
  const int64_t n = int64_t(names.size());
  for (int64_t b0 = 0; b0 < n; b0 += eo.batch) {
    ctx.check_stop();
    ctx.report(stage, double(b0), double(n));
    const int64_t b1 = std::min(n, b0 + eo.batch);
    const std::vector<std::string> chunk(names.begin() + b0, names.begin() + b1);
    const torch::Tensor x = load_image_batch(root, chunk, eo);
    torch::NoGradGuard no_grad;
    parts.push_back(net->features(x));
  }
  ctx.report(stage, double(n), double(n));
  return torch::cat(parts, 0);
}

// (query, database) index pairs within the non-trivial positive radius.
std::vector<std::pair<int64_t, int64_t>> positive_pairs(const PlaceDataset& d) {
  const Positives p = positives_within_radius(d.utm_db, d.utm_q, d.stun_radius());
  std::vector<std::pair<int64_t, int64_t>> pairs;
  for (int64_t q = 0; q < p.num_queries(); ++q)
    for (const int64_t* it = p.begin(q); it != p.end(q); ++it) pairs.push_back({q, *it});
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

}  // namespace

PfeTrainResult train_pfe(const PfeTrainOptions& opt, const JobContext& ctx) {
  validate(opt.preset);
  PlaceDataset train = opt.train, val = opt.val;
  check_training_split(train, "training");
  check_training_split(val, "validation");
  const TrainingRun run(opt.out_dir, "train-baseline");
  PfeTrainResult result;

  LoadedModel teacher = load_model(opt.teacher, opt.preset.input_size);
  trainable_net(teacher, opt.teacher.string());
  if (teacher.net->has_variance()) {
    throw StunError(opt.teacher.string() + ": has a variance head; PFE starts from a teacher");
  }
  result.bad_images = handle_bad_images(train, val, opt.skip_bad_images, opt.out_dir, ctx);

  ModelInfo info;
  info.net = teacher.info.net;
  info.net.has_variance = true;
  info.net.variance_dim = 0;
  info.net.variance_activation = VarianceActivation::kSoftplus;
  info.input_size = teacher.info.input_size;
  info.kind = "pfe";
  info.loss = teacher.info.loss.empty() ? "triplet" : teacher.info.loss;

  torch::manual_seed(opt.seed);
  PlaceNet net(info.net);
  EpochCurves curves;
  int start_epoch = 0;
  double lr = opt.preset.student_learning_rate, best_val = 1e300;
  if (opt.resume) {
    LoadedModel lm = run.load_last();
    net = lm.net;
    try {
      const auto& s = lm.info.sidecar;
      start_epoch = s.at("epoch").get<int>() + 1;
      lr = s.at("learning_rate").get<double>() * opt.preset.lr_decay;
      result.best_epoch = s.at("best_epoch").get<int>();
      best_val = s.at("best_val_loss").get<double>();
      curves = EpochCurves::from_json(s.at("curves"), run.last().string());
      for (size_t i = 0; i < curves.size(); ++i) {
        PfeEpoch e;
        e.epoch = int(curves.at("epoch", i));
        e.loss = curves.at("loss", i);
        e.val_loss = curves.at("val_loss", i);
        e.sigma_sq_mean = curves.at("sigma_sq_mean", i);
        e.learning_rate = curves.at("learning_rate", i);
        e.seconds = curves.at("seconds", i);
        result.epochs.push_back(e);
      }
    } catch (const nlohmann::json::exception& e) {
      throw StunError(sidecar_path(run.last()).string() + ": cannot resume: " + e.what());
    }
  } else {
    std::vector<std::pair<std::string, torch::Tensor>> state;
    for (const auto& p : teacher.net->named_parameters()) state.emplace_back(p.key(), p.value());
    for (const auto& b : teacher.net->named_buffers()) state.emplace_back(b.key(), b.value());
    for (const auto& p : net->named_parameters()) {
      if (p.key().rfind("var_head", 0) == 0)
        state.emplace_back(p.key(), p.value().detach().clone());
    }
    assign_state(net, state, opt.teacher.string());
  }
  // Only the variance head trains.
  for (auto& p : net->backbone->parameters()) p.set_requires_grad(false);
  net->eval();
  torch::optim::Adam optimizer(trainable_parameters(*net),
                               torch::optim::AdamOptions(lr).weight_decay(opt.preset.weight_decay));
  if (opt.resume) run.load_optimizer(optimizer);
  set_learning_rate(optimizer, lr);

  EmbedOptions eo;
  eo.input_size = info.input_size;
  eo.batch = 64;
  const PairFeatures tr = pair_features(
      features_of(net, train.q_root, train.q_images, eo, "features train queries", ctx),
      features_of(net, train.db_root, train.db_images, eo, "features train database", ctx));
  const PairFeatures va =
      pair_features(features_of(net, val.q_root, val.q_images, eo, "features val queries", ctx),
                    features_of(net, val.db_root, val.db_images, eo, "features val database", ctx));
  const auto train_pairs = positive_pairs(train), val_pairs = positive_pairs(val);
  if (train_pairs.empty()) throw StunError("PFE: no training query has a positive");
  if (val_pairs.empty()) throw StunError("PFE: no validation query has a positive");
  auto index_tensor = [](const std::vector<std::pair<int64_t, int64_t>>& pairs, bool first) {
    std::vector<int64_t> v;
    for (const auto& p : pairs) v.push_back(first ? p.first : p.second);
    return torch::tensor(v, torch::kInt64);
  };
  const torch::Tensor vq = index_tensor(val_pairs, true), vd = index_tensor(val_pairs, false);

  const int64_t bs = opt.preset.student_batch_size;
  for (int epoch = start_epoch; epoch < opt.preset.student_epochs; ++epoch) {
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<size_t> order(train_pairs.size());
    std::iota(order.begin(), order.end(), size_t(0));
    std::mt19937_64 rng(opt.seed * 1000003ULL + uint64_t(epoch));
    std::shuffle(order.begin(), order.end(), rng);
    int64_t n = int64_t(order.size());
    if (opt.max_steps_per_epoch > 0) n = std::min(n, opt.max_steps_per_epoch * bs);
    const std::string stage =
        "epoch " + std::to_string(epoch + 1) + "/" + std::to_string(opt.preset.student_epochs);
    double loss_sum = 0;
    int64_t steps = 0;
    for (int64_t b0 = 0; b0 < n; b0 += bs) {
      ctx.check_stop();
      ctx.report(stage, double(b0), double(n),
                 steps > 0 ? "loss " + format_loss(loss_sum / double(steps)) : "");
      const int64_t b1 = std::min(n, b0 + bs);
      std::vector<int64_t> qi, di;
      for (int64_t i = b0; i < b1; ++i) {
        qi.push_back(train_pairs[order[size_t(i)]].first);
        di.push_back(train_pairs[order[size_t(i)]].second);
      }
      const torch::Tensor loss =
          batch_loss(net, tr, torch::tensor(qi, torch::kInt64), torch::tensor(di, torch::kInt64));
      optimizer.zero_grad();
      loss.backward();
      optimizer.step();
      loss_sum += loss.item<double>();
      ++steps;
    }
    PfeEpoch rec;
    rec.epoch = epoch;
    rec.loss = steps > 0 ? loss_sum / double(steps) : 0.0;
    {
      torch::NoGradGuard no_grad;
      rec.val_loss = batch_loss(net, va, vq, vd).item<double>();
      rec.sigma_sq_mean = head(net, va.f_q).mean().item<double>();
    }
    rec.learning_rate = lr;
    rec.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    result.epochs.push_back(rec);
    curves.add(curve_row(rec));
    const bool improved = rec.val_loss < best_val;
    if (improved) best_val = rec.val_loss, result.best_epoch = epoch;
    nlohmann::ordered_json extra;
    extra["preset"] = to_json(opt.preset);
    extra["teacher"] = fs::absolute(opt.teacher).string();
    extra["seed"] = opt.seed;
    extra["epoch"] = epoch;
    extra["learning_rate"] = lr;
    extra["best_epoch"] = result.best_epoch;
    extra["best_val_loss"] = best_val;
    extra["metrics"] = {{"val_loss", rec.val_loss}, {"loss", rec.loss}};
    run.save_epoch(net, info, optimizer, extra, {}, improved, curves);
    if (opt.on_epoch) opt.on_epoch(rec);
    lr *= opt.preset.lr_decay;
    set_learning_rate(optimizer, lr);
  }
  result.best_checkpoint = run.best();
  result.last_checkpoint = run.last();
  return result;
}

}  // namespace stun
