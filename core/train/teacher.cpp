#include "core/train/teacher.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <future>
#include <random>
#include <sstream>

#include "core/eval/knn.h"
#include "core/eval/positives.h"
#include "core/eval/recognition.h"
#include "core/model/baseline_losses.h"
#include "core/model/losses.h"
#include "core/train/embed.h"
#include "core/train/mining.h"
#include "core/train/model_file.h"
#include "core/train/training_run.h"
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

std::vector<std::pair<std::string, double>> curve_row(const EpochRecord& e) {
  return {{"epoch", e.epoch},
          {"loss", e.loss},
          {"recall@1", e.val_recall1},
          {"tuples", double(e.tuples)},
          {"skipped", double(e.skipped)},
          {"learning_rate", e.learning_rate},
          {"seconds", e.seconds}};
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
  // Where the weights started, for a student that starts there too.
  const std::string pretrained_record =
      opt.pretrained.empty() ? "" : fs::absolute(opt.pretrained).string();
  EpochCurves curves;
  int start_epoch = 0, since_best = 0;
  double lr = opt.preset.learning_rate;
  MiningConfig mc;
  mc.random_negatives = opt.preset.mining_random_negatives;
  mc.nearest_negatives = opt.preset.mining_nearest;
  mc.negatives_per_tuple = opt.preset.negatives_per_tuple;
  mc.margin = margin;
  mc.contrastive = loss_kind == TeacherLoss::kContrastive;
  mc.seed = opt.seed;
  TupleMiner miner(train, mc);

  // The state of last.pt's sidecar: what --resume reads back.
  nlohmann::ordered_json last_side;
  last_side["preset"] = to_json(opt.preset);
  last_side["seed"] = opt.seed;
  last_side["pretrained"] = pretrained_record;
  last_side["epoch"] = -1;
  last_side["learning_rate"] = lr / opt.preset.lr_decay;
  last_side["epochs_since_best"] = 0;
  last_side["best_epoch"] = -1;
  last_side["best_recall@1"] = -1.0;
  last_side["curves"] = curves.to_json();
  last_side["remembered_negatives"] = miner.remembered();
  nlohmann::json partial;  // set when resuming an interrupted epoch
  if (opt.resume) {
    LoadedModel lm = run.load_last();
    net = lm.net;
    try {
      const auto& s = lm.info.sidecar;
      start_epoch = s.at("epoch").get<int>() + 1;
      lr = s.at("learning_rate").get<double>() * opt.preset.lr_decay;
      since_best = s.at("epochs_since_best").get<int>();
      result.best_epoch = s.at("best_epoch").get<int>();
      result.best_recall1 = s.at("best_recall@1").get<double>();
      curves = EpochCurves::from_json(s.at("curves"), run.last().string());
      for (size_t i = 0; i < curves.size(); ++i) result.epochs.push_back(record_from(curves, i));
      miner.set_remembered(s.at("remembered_negatives").get<std::vector<std::vector<int64_t>>>());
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
  }
  torch::optim::Adam optimizer(trainable_parameters(*net),
                               torch::optim::AdamOptions(lr).weight_decay(opt.preset.weight_decay));
  if (opt.resume) run.load_optimizer(optimizer);
  set_learning_rate(optimizer, lr);

  EmbedOptions eo;
  eo.input_size = info.input_size;
  eo.batch = 64;
  for (int epoch = start_epoch; epoch < opt.preset.epochs; ++epoch) {
    const auto t0 = std::chrono::steady_clock::now();
    ctx.check_stop();
    MinedEpoch mined;
    std::mt19937_64 rng(opt.seed * 1000003ULL + uint64_t(epoch));
    int64_t first_tuple = 0, steps = 0;
    double loss_sum = 0, seconds_before = 0;
    if (!partial.is_null()) {
      // An interrupted epoch: its tuples, shuffled order and progress as saved.
      try {
        mined.tuples = tuples_from_json(partial.at("tuples"));
        mined.skipped = partial.at("skipped").get<int64_t>();
        first_tuple = partial.at("next_tuple").get<int64_t>();
        steps = partial.at("steps").get<int64_t>();
        loss_sum = partial.at("loss_sum").get<double>();
        seconds_before = partial.at("seconds").get<double>();
        std::istringstream(partial.at("rng").get<std::string>()) >> rng;
        miner.set_remembered(
            partial.at("remembered_negatives").get<std::vector<std::vector<int64_t>>>());
      } catch (const nlohmann::json::exception& e) {
        throw StunError(sidecar_path(run.last()).string() +
                        ": cannot resume the interrupted epoch: " + e.what());
      }
      partial = nullptr;
    } else {
      // 1. Cache refresh and mining.
      const Embeddings db =
          embed_images(net, train.db_root, train.db_images, eo, "cache database", ctx);
      const Embeddings qe =
          embed_images(net, train.q_root, train.q_images, eo, "cache queries", ctx);
      mined = miner.mine(db.mu, qe.mu, epoch, ctx);
      std::shuffle(mined.tuples.begin(), mined.tuples.end(), rng);
      if (opt.preset.tuples_per_epoch > 0 &&
          int64_t(mined.tuples.size()) > opt.preset.tuples_per_epoch) {
        mined.tuples.resize(size_t(opt.preset.tuples_per_epoch));
      }
      if (opt.max_steps_per_epoch > 0) {
        mined.tuples.resize(
            std::min(mined.tuples.size(), size_t(opt.max_steps_per_epoch * opt.preset.batch_size)));
      }
    }
    // 2. Steps over batches of tuples.
    net->train();
    const int64_t bs = opt.preset.batch_size, nt = int64_t(mined.tuples.size());
    const std::string stage =
        "epoch " + std::to_string(epoch + 1) + "/" + std::to_string(opt.preset.epochs);
    int64_t b0 = first_tuple;
    double val_recall1 = 0;
    const int64_t max_neg = opt.preset.negatives_per_tuple;
    // The image names of the batch starting at tuple t0 (draws the quadruplet
    // second negatives from rng, in batch order).
    auto batch_names = [&](int64_t t0) {
      std::pair<std::vector<std::string>, std::vector<std::string>> names;  // queries, database
      for (int64_t t = t0; t < std::min(nt, t0 + bs); ++t) {
        const Tuple& tu = mined.tuples[size_t(t)];
        names.first.push_back(train.q_images[size_t(tu.query)]);
        names.second.push_back(train.db_images[size_t(tu.positive)]);
        for (int64_t n = 0; n < max_neg; ++n) {
          const int64_t idx =
              tu.negatives[size_t(std::min<int64_t>(n, int64_t(tu.negatives.size()) - 1))];
          names.second.push_back(train.db_images[size_t(idx)]);
        }
        if (loss_kind == TeacherLoss::kQuadruplet)
          names.second.push_back(train.db_images[size_t(second_negative(train, tu, rng))]);
      }
      return names;
    };
    // Images of the next batch decode while the current one trains. The RNG
    // state before a batch's names were drawn is what an interrupt saves.
    std::mt19937_64 rng_before_batch = rng;
    auto load = [&](int64_t t0) {
      rng_before_batch = rng;
      return std::async(std::launch::async, [&train, &eo, names = batch_names(t0)] {
        return std::pair{load_image_batch(train.q_root, names.first, eo),
                         load_image_batch(train.db_root, names.second, eo)};
      });
    };
    std::future<std::pair<torch::Tensor, torch::Tensor>> next;
    if (b0 < nt) next = load(b0);
    std::mt19937_64 rng_at_b0 = rng_before_batch;
    try {
      for (; b0 < nt; b0 += bs) {
        rng_at_b0 = rng_before_batch;
        ctx.check_stop();
        ctx.report(stage, double(b0), double(nt),
                   steps > 0 ? "loss " + format_loss(loss_sum / double(steps)) : "");
        const int64_t nb = std::min(nt, b0 + bs) - b0;
        const auto [qimg, dimg] = next.get();
        if (b0 + bs < nt) next = load(b0 + bs);
        const PlaceOutput out_q = net->forward(qimg);
        const PlaceOutput out_db = net->forward(dimg);
        const torch::Tensor mu_q = out_q.mu;
        const int64_t per = 1 + max_neg + (loss_kind == TeacherLoss::kQuadruplet ? 1 : 0);
        const torch::Tensor mu_db = out_db.mu.view({nb, per, -1});
        const torch::Tensor pos = mu_db.select(1, 0);
        const torch::Tensor negs = mu_db.narrow(1, 1, max_neg);
        torch::Tensor mask = torch::zeros({nb, max_neg}, torch::kBool);
        for (int64_t t = 0; t < nb; ++t) {
          const int64_t k = int64_t(mined.tuples[size_t(b0 + t)].negatives.size());
          mask.select(0, t).narrow(0, 0, std::min(k, max_neg)).fill_(true);
        }
        torch::Tensor loss;
        if (btl) {
          const torch::Tensor var_db = out_db.s.view({nb, per, 1});
          loss = bayesian_triplet_loss(mu_q, out_q.s, pos, var_db.select(1, 0), negs,
                                       var_db.narrow(1, 1, max_neg), mask);
        } else {
          switch (loss_kind) {
            case TeacherLoss::kContrastive:
              loss = contrastive_loss(mu_q, pos, negs, mask, margin);
              break;
            case TeacherLoss::kTriplet:
              loss = triplet_loss(mu_q, pos, negs, mask, margin);
              break;
            case TeacherLoss::kQuadruplet:
              loss =
                  quadruplet_loss(mu_q, pos, negs, mu_db.select(1, per - 1), mask, margin, margin);
              break;
          }
        }
        optimizer.zero_grad();
        loss.backward();
        optimizer.step();
        loss_sum += loss.item<double>();
        ++steps;
      }
      val_recall1 = validation_recall1(net, val, eo, ctx);
    } catch (const Cancelled&) {
      // Save where this epoch stands; --resume continues at batch b0 with
      // the same tuples, order and random state (b0 = nt: at validation).
      if (next.valid()) next.wait();  // the prefetch may be drawing from rng
      std::ostringstream rng_state;
      rng_state << (b0 < nt ? rng_at_b0 : rng);
      nlohmann::ordered_json p;
      p["epoch"] = epoch;
      p["learning_rate"] = lr;
      p["next_tuple"] = b0;
      p["steps"] = steps;
      p["loss_sum"] = loss_sum;
      p["seconds"] = seconds_before + seconds_since(t0);
      p["skipped"] = mined.skipped;
      p["rng"] = rng_state.str();
      p["remembered_negatives"] = miner.remembered();
      p["tuples"] = tuples_to_json(mined.tuples);
      run.save_partial(net, info, optimizer, last_side, p);
      throw;
    }
    // 3. Validation, bookkeeping, checkpoints.
    EpochRecord rec;
    rec.epoch = epoch;
    rec.loss = steps > 0 ? loss_sum / double(steps) : 0.0;
    rec.tuples = nt;
    rec.skipped = mined.skipped;
    rec.learning_rate = lr;
    rec.val_recall1 = val_recall1;
    rec.seconds = seconds_before + seconds_since(t0);
    result.epochs.push_back(rec);
    curves.add(curve_row(rec));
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
    extra["pretrained"] = pretrained_record;
    extra["epoch"] = epoch;
    extra["learning_rate"] = lr;
    extra["epochs_since_best"] = since_best;
    extra["best_epoch"] = result.best_epoch;
    extra["best_recall@1"] = result.best_recall1;
    extra["metrics"] = {{"val_recall@1", rec.val_recall1}, {"loss", rec.loss}};
    const nlohmann::ordered_json resume{{"remembered_negatives", miner.remembered()}};
    run.save_epoch(net, info, optimizer, extra, resume, improved, curves);
    last_side = extra;
    last_side["curves"] = curves.to_json();
    last_side["remembered_negatives"] = miner.remembered();
    if (opt.on_epoch) opt.on_epoch(rec);
    if (since_best >= opt.preset.early_stopping_patience) {
      result.stopped_early = true;
      break;
    }
    // Per-epoch decay.
    lr *= opt.preset.lr_decay;
    set_learning_rate(optimizer, lr);
  }
  result.best_checkpoint = run.best();
  result.last_checkpoint = run.last();
  return result;
}

}  // namespace stun
