#include "core/train/teacher.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>

#include "core/eval/knn.h"
#include "core/eval/positives.h"
#include "core/eval/recognition.h"
#include "core/model/losses.h"
#include "core/train/embed.h"
#include "core/train/mining.h"
#include "core/train/model_file.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"

namespace stun {
namespace fs = std::filesystem;
namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// recall@1 of the current model on a split (database and queries embedded).
double validation_recall1(PlaceNet& net, const PlaceDataset& val, const EmbedOptions& eo,
                          const JobContext& ctx) {
  const Embeddings db = embed_images(net, val.db_root, val.db_images, eo, "val database", ctx);
  const Embeddings q = embed_images(net, val.q_root, val.q_images, eo, "val queries", ctx);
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

nlohmann::ordered_json curves_json(const std::vector<EpochRecord>& epochs) {
  nlohmann::ordered_json j;
  for (const char* k :
       {"epoch", "loss", "recall@1", "tuples", "skipped", "learning_rate", "seconds"}) {
    j[k] = nlohmann::ordered_json::array();
  }
  for (const auto& e : epochs) {
    j["epoch"].push_back(e.epoch);
    j["loss"].push_back(e.loss);
    j["recall@1"].push_back(e.val_recall1);
    j["tuples"].push_back(e.tuples);
    j["skipped"].push_back(e.skipped);
    j["learning_rate"].push_back(e.learning_rate);
    j["seconds"].push_back(e.seconds);
  }
  return j;
}

std::vector<EpochRecord> curves_from_json(const nlohmann::json& j) {
  std::vector<EpochRecord> out;
  for (size_t i = 0; i < j.at("epoch").size(); ++i) {
    EpochRecord e;
    e.epoch = j["epoch"][i].get<int>();
    e.loss = j["loss"][i].get<double>();
    e.val_recall1 = j["recall@1"][i].get<double>();
    e.tuples = j["tuples"][i].get<int64_t>();
    e.skipped = j["skipped"][i].get<int64_t>();
    e.learning_rate = j["learning_rate"][i].get<double>();
    e.seconds = j["seconds"][i].get<double>();
    out.push_back(e);
  }
  return out;
}

}  // namespace

TeacherTrainResult train_teacher(const TeacherTrainOptions& opt, const JobContext& ctx) {
  validate(opt.preset);
  const TeacherLoss loss_kind = teacher_loss_from_string(opt.loss);
  const double margin = opt.preset.margin > 0 ? opt.preset.margin : default_margin(loss_kind);
  if (opt.out_dir.empty()) throw StunError("train-teacher: an output folder is needed");
  std::error_code ec;
  fs::create_directories(opt.out_dir, ec);
  if (ec) throw StunError(opt.out_dir.string() + ": cannot create folder: " + ec.message());
  const fs::path last = opt.out_dir / "last.pt", best = opt.out_dir / "best.pt";

  ModelInfo info;
  info.net.arch = backbone_arch_from_string(opt.preset.backbone);
  info.net.has_variance = false;
  info.input_size = opt.preset.input_size;
  info.kind = "teacher";
  info.loss = opt.loss;

  torch::manual_seed(opt.seed);
  PlaceNet net(info.net);
  TeacherTrainResult result;
  int start_epoch = 0, since_best = 0;
  double lr = opt.preset.learning_rate;
  MiningConfig mc;
  mc.random_negatives = opt.preset.mining_random_negatives;
  mc.nearest_negatives = opt.preset.mining_nearest;
  mc.negatives_per_tuple = opt.preset.negatives_per_tuple;
  mc.margin = margin;
  mc.contrastive = loss_kind == TeacherLoss::kContrastive;
  mc.seed = opt.seed;
  TupleMiner miner(opt.train, mc);

  if (opt.resume) {
    if (!fs::exists(last)) throw StunError(last.string() + ": nothing to resume");
    LoadedModel lm = load_model(last);
    net = lm.net;
    const auto& s = lm.info.sidecar;
    start_epoch = s.at("epoch").get<int>() + 1;
    lr = s.at("learning_rate").get<double>() * opt.preset.lr_decay;
    since_best = s.at("epochs_since_best").get<int>();
    result.best_epoch = s.at("best_epoch").get<int>();
    result.best_recall1 = s.at("best_recall@1").get<double>();
    result.epochs = curves_from_json(s.at("curves"));
    miner.set_remembered(s.at("remembered_negatives").get<std::vector<std::vector<int64_t>>>());
  } else if (!opt.pretrained.empty()) {
    LoadedModel lm = load_model(opt.pretrained, info.input_size);
    if (lm.info.net.arch != info.net.arch) {
      throw StunError(opt.pretrained.string() + ": is a " + to_string(lm.info.net.arch) +
                      " but the preset trains a " + to_string(info.net.arch));
    }
    std::vector<std::pair<std::string, torch::Tensor>> state;
    for (const auto& p : lm.net->named_parameters()) {
      if (p.key().rfind("var_head", 0) != 0) state.emplace_back(p.key(), p.value());
    }
    for (const auto& b : lm.net->named_buffers()) state.emplace_back(b.key(), b.value());
    assign_state(net, state, opt.pretrained.string());
  }
  torch::optim::Adam optimizer(trainable_parameters(*net),
                               torch::optim::AdamOptions(lr).weight_decay(opt.preset.weight_decay));
  if (opt.resume && fs::exists(fs::path(last.string() + ".optim"))) {
    torch::load(optimizer, last.string() + ".optim");
    for (auto& g : optimizer.param_groups())
      static_cast<torch::optim::AdamOptions&>(g.options()).lr(lr);
  }

  EmbedOptions eo;
  eo.input_size = info.input_size;
  eo.batch = 64;
  for (int epoch = start_epoch; epoch < opt.preset.epochs; ++epoch) {
    const auto t0 = std::chrono::steady_clock::now();
    ctx.check_stop();
    // 1. Cache refresh and mining.
    const Embeddings db =
        embed_images(net, opt.train.db_root, opt.train.db_images, eo, "cache database", ctx);
    const Embeddings qe =
        embed_images(net, opt.train.q_root, opt.train.q_images, eo, "cache queries", ctx);
    MinedEpoch mined = miner.mine(db.mu, qe.mu, epoch, ctx);
    std::mt19937_64 rng(opt.seed * 1000003ULL + uint64_t(epoch));
    std::shuffle(mined.tuples.begin(), mined.tuples.end(), rng);
    if (opt.max_steps_per_epoch > 0) {
      mined.tuples.resize(
          std::min(mined.tuples.size(), size_t(opt.max_steps_per_epoch * opt.preset.batch_size)));
    }
    // 2. Steps over batches of tuples.
    net->train();
    double loss_sum = 0;
    int64_t steps = 0;
    const int64_t bs = opt.preset.batch_size, nt = int64_t(mined.tuples.size());
    for (int64_t b0 = 0; b0 < nt; b0 += bs) {
      ctx.check_stop();
      ctx.report("epoch " + std::to_string(epoch + 1) + "/" + std::to_string(opt.preset.epochs),
                 double(b0), double(nt));
      const int64_t b1 = std::min(nt, b0 + bs), nb = b1 - b0;
      const int64_t max_neg = opt.preset.negatives_per_tuple;
      std::vector<std::string> q_names, db_names;
      for (int64_t t = b0; t < b1; ++t) {
        const Tuple& tu = mined.tuples[size_t(t)];
        q_names.push_back(opt.train.q_images[size_t(tu.query)]);
        db_names.push_back(opt.train.db_images[size_t(tu.positive)]);
        for (int64_t n = 0; n < max_neg; ++n) {
          const int64_t idx =
              tu.negatives[size_t(std::min<int64_t>(n, int64_t(tu.negatives.size()) - 1))];
          db_names.push_back(opt.train.db_images[size_t(idx)]);
        }
        if (loss_kind == TeacherLoss::kQuadruplet) {
          db_names.push_back(opt.train.db_images[size_t(second_negative(opt.train, tu, rng))]);
        }
      }
      const torch::Tensor qimg = load_image_batch(opt.train.q_root, q_names, eo);
      const torch::Tensor dimg = load_image_batch(opt.train.db_root, db_names, eo);
      const torch::Tensor mu_q = net->forward(qimg).mu;
      const int64_t per = 1 + max_neg + (loss_kind == TeacherLoss::kQuadruplet ? 1 : 0);
      const torch::Tensor mu_db = net->forward(dimg).mu.view({nb, per, -1});
      const torch::Tensor pos = mu_db.select(1, 0);
      const torch::Tensor negs = mu_db.narrow(1, 1, max_neg);
      torch::Tensor mask = torch::zeros({nb, max_neg}, torch::kBool);
      for (int64_t t = 0; t < nb; ++t) {
        const int64_t k = int64_t(mined.tuples[size_t(b0 + t)].negatives.size());
        mask.select(0, t).narrow(0, 0, std::min(k, max_neg)).fill_(true);
      }
      torch::Tensor loss;
      switch (loss_kind) {
        case TeacherLoss::kContrastive:
          loss = contrastive_loss(mu_q, pos, negs, mask, margin);
          break;
        case TeacherLoss::kTriplet:
          loss = triplet_loss(mu_q, pos, negs, mask, margin);
          break;
        case TeacherLoss::kQuadruplet:
          loss = quadruplet_loss(mu_q, pos, negs, mu_db.select(1, per - 1), mask, margin, margin);
          break;
      }
      optimizer.zero_grad();
      loss.backward();
      optimizer.step();
      loss_sum += loss.item<double>();
      ++steps;
    }
    // 3. Validation, bookkeeping, checkpoints.
    EpochRecord rec;
    rec.epoch = epoch;
    rec.loss = steps > 0 ? loss_sum / double(steps) : 0.0;
    rec.tuples = nt;
    rec.skipped = mined.skipped;
    rec.learning_rate = lr;
    rec.val_recall1 = validation_recall1(net, opt.val, eo, ctx);
    rec.seconds = seconds_since(t0);
    result.epochs.push_back(rec);
    const bool improved = rec.val_recall1 > result.best_recall1;
    if (improved) {
      result.best_recall1 = rec.val_recall1;
      result.best_epoch = epoch;
      since_best = 0;
    } else {
      ++since_best;
    }
    nlohmann::ordered_json extra;
    extra["preset"] = to_json(opt.preset);
    extra["seed"] = opt.seed;
    extra["epoch"] = epoch;
    extra["learning_rate"] = lr;
    extra["epochs_since_best"] = since_best;
    extra["best_epoch"] = result.best_epoch;
    extra["best_recall@1"] = result.best_recall1;
    extra["metrics"] = {{"val_recall@1", rec.val_recall1}, {"loss", rec.loss}};
    extra["curves"] = curves_json(result.epochs);
    if (improved) save_model(net, info, best, extra);
    extra["remembered_negatives"] = miner.remembered();
    write_atomically(fs::path(last.string() + ".optim"),
                     [&](const fs::path& tmp) { torch::save(optimizer, tmp.string()); });
    save_model(net, info, last, extra);
    write_text_atomically(opt.out_dir / "curves.json", curves_json(result.epochs).dump(2) + "\n");
    if (since_best >= opt.preset.early_stopping_patience) {
      result.stopped_early = true;
      break;
    }
    // Per-epoch decay.
    lr *= opt.preset.lr_decay;
    for (auto& g : optimizer.param_groups())
      static_cast<torch::optim::AdamOptions&>(g.options()).lr(lr);
  }
  result.best_checkpoint = best;
  result.last_checkpoint = last;
  return result;
}

}  // namespace stun
