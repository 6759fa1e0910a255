#include "core/train/student.h"

#include <algorithm>
#include <chrono>
#include <numeric>
#include <random>

#include "core/eval/evaluation.h"
#include "core/eval/knn.h"
#include "core/eval/positives.h"
#include "core/model/losses.h"
#include "core/train/embed.h"
#include "core/train/model_file.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"

namespace stun {
namespace fs = std::filesystem;
namespace {

struct ValResult {
  double recall1 = 0, ece = 0, mean = 0, min = 0, max = 0;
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
  return r;
}

nlohmann::ordered_json curves_json(const std::vector<StudentEpoch>& epochs) {
  nlohmann::ordered_json j;
  for (const char* k : {"epoch", "loss", "recall@1", "ece_recall@1", "sigma_sq_mean",
                        "sigma_sq_min", "sigma_sq_max", "learning_rate", "seconds"}) {
    j[k] = nlohmann::ordered_json::array();
  }
  for (const auto& e : epochs) {
    j["epoch"].push_back(e.epoch);
    j["loss"].push_back(e.loss);
    j["recall@1"].push_back(e.val_recall1);
    j["ece_recall@1"].push_back(e.val_ece_r1);
    j["sigma_sq_mean"].push_back(e.sigma_sq_mean);
    j["sigma_sq_min"].push_back(e.sigma_sq_min);
    j["sigma_sq_max"].push_back(e.sigma_sq_max);
    j["learning_rate"].push_back(e.learning_rate);
    j["seconds"].push_back(e.seconds);
  }
  return j;
}

std::vector<StudentEpoch> curves_from_json(const nlohmann::json& j) {
  std::vector<StudentEpoch> out;
  for (size_t i = 0; i < j.at("epoch").size(); ++i) {
    StudentEpoch e;
    e.epoch = j["epoch"][i].get<int>();
    e.loss = j["loss"][i].get<double>();
    e.val_recall1 = j["recall@1"][i].get<double>();
    e.val_ece_r1 = j["ece_recall@1"][i].get<double>();
    e.sigma_sq_mean = j["sigma_sq_mean"][i].get<double>();
    e.sigma_sq_min = j["sigma_sq_min"][i].get<double>();
    e.sigma_sq_max = j["sigma_sq_max"][i].get<double>();
    e.learning_rate = j["learning_rate"][i].get<double>();
    e.seconds = j["seconds"][i].get<double>();
    out.push_back(e);
  }
  return out;
}

}  // namespace

StudentTrainResult train_student(const StudentTrainOptions& opt, const JobContext& ctx) {
  validate(opt.preset);
  const StudentLossForm form = student_loss_form_from_string(opt.loss_form);
  if (opt.select_by != "ece" && opt.select_by != "recall") {
    throw StunError("--select must be 'ece' or 'recall', got '" + opt.select_by + "'");
  }
  if (opt.out_dir.empty()) throw StunError("train-student: an output folder is needed");
  std::error_code ec;
  fs::create_directories(opt.out_dir, ec);
  if (ec) throw StunError(opt.out_dir.string() + ": cannot create folder: " + ec.message());
  const fs::path last = opt.out_dir / "last.pt", best = opt.out_dir / "best.pt";

  LoadedModel teacher = load_model(opt.teacher, opt.preset.input_size);
  if (teacher.net->has_variance()) {
    throw StunError(opt.teacher.string() +
                    ": is a student (it has a variance head), not a teacher");
  }
  teacher.net->eval();
  for (auto& p : teacher.net->parameters()) p.set_requires_grad(false);
  const TeacherLoss teacher_loss = teacher.info.loss.empty()
                                       ? TeacherLoss::kTriplet
                                       : teacher_loss_from_string(teacher.info.loss);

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
  StudentTrainResult result;
  int start_epoch = 0;
  double lr = opt.preset.student_learning_rate;
  double best_score = 1e300;  // lower is better (ECE, or -recall@1)
  if (opt.resume) {
    if (!fs::exists(last)) throw StunError(last.string() + ": nothing to resume");
    LoadedModel lm = load_model(last);
    net = lm.net;
    const auto& s = lm.info.sidecar;
    start_epoch = s.at("epoch").get<int>() + 1;
    lr = s.at("learning_rate").get<double>() * opt.preset.lr_decay;
    result.best_epoch = s.at("best_epoch").get<int>();
    best_score = s.at("best_score").get<double>();
    result.epochs = curves_from_json(s.at("curves"));
  } else if (opt.init_from_teacher) {
    std::vector<std::pair<std::string, torch::Tensor>> state;
    for (const auto& p : teacher.net->named_parameters()) state.emplace_back(p.key(), p.value());
    for (const auto& b : teacher.net->named_buffers()) state.emplace_back(b.key(), b.value());
    for (const auto& p : net->named_parameters()) {
      if (p.key().rfind("var_head", 0) == 0)
        state.emplace_back(p.key(), p.value().detach().clone());
    }
    assign_state(net, state, opt.teacher.string());
  }
  torch::optim::Adam optimizer(trainable_parameters(*net),
                               torch::optim::AdamOptions(lr).weight_decay(opt.preset.weight_decay));
  const fs::path optim_file(last.string() + ".optim");
  if (opt.resume && fs::exists(optim_file)) torch::load(optimizer, optim_file.string());
  for (auto& g : optimizer.param_groups())
    static_cast<torch::optim::AdamOptions&>(g.options()).lr(lr);

  // Every training image, database then queries, as (root, name).
  std::vector<std::pair<bool, std::string>> images;  // true: query
  for (const auto& n : opt.train.db_images) images.push_back({false, n});
  for (const auto& n : opt.train.q_images) images.push_back({true, n});
  if (images.empty()) throw StunError("train-student: the training split has no images");
  EmbedOptions eo;
  eo.input_size = info.input_size;
  eo.batch = 64;
  for (int epoch = start_epoch; epoch < opt.preset.student_epochs; ++epoch) {
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<size_t> order(images.size());
    std::iota(order.begin(), order.end(), size_t(0));
    std::mt19937_64 rng(opt.seed * 1000003ULL + uint64_t(epoch));
    std::shuffle(order.begin(), order.end(), rng);
    const int64_t bs = opt.preset.student_batch_size;
    int64_t n = int64_t(order.size());
    if (opt.max_steps_per_epoch > 0) n = std::min(n, opt.max_steps_per_epoch * bs);
    net->train();
    double loss_sum = 0;
    int64_t steps = 0;
    for (int64_t b0 = 0; b0 < n; b0 += bs) {
      ctx.check_stop();
      ctx.report(
          "epoch " + std::to_string(epoch + 1) + "/" + std::to_string(opt.preset.student_epochs),
          double(b0), double(n));
      const int64_t b1 = std::min(n, b0 + bs);
      std::vector<std::string> db_names, q_names;
      for (int64_t i = b0; i < b1; ++i) {
        const auto& [is_q, name] = images[order[size_t(i)]];
        (is_q ? q_names : db_names).push_back(name);
      }
      std::vector<torch::Tensor> parts;
      if (!db_names.empty()) parts.push_back(load_image_batch(opt.train.db_root, db_names, eo));
      if (!q_names.empty()) parts.push_back(load_image_batch(opt.train.q_root, q_names, eo));
      const torch::Tensor x = torch::cat(parts, 0);
      torch::Tensor mu_t;
      {
        torch::NoGradGuard no_grad;
        mu_t = teacher.net->forward(x).mu;
      }
      const PlaceOutput o = net->forward(x);
      const torch::Tensor loss = student_loss(form, o.mu, mu_t, o.s, teacher_loss);
      optimizer.zero_grad();
      loss.backward();
      optimizer.step();
      loss_sum += loss.item<double>();
      ++steps;
    }
    StudentEpoch rec;
    rec.epoch = epoch;
    rec.loss = steps > 0 ? loss_sum / double(steps) : 0.0;
    rec.learning_rate = lr;
    const ValResult v = validate_student(net, opt.val, eo, ctx);
    rec.val_recall1 = v.recall1;
    rec.val_ece_r1 = v.ece;
    rec.sigma_sq_mean = v.mean;
    rec.sigma_sq_min = v.min;
    rec.sigma_sq_max = v.max;
    rec.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    result.epochs.push_back(rec);
    const double score = opt.select_by == "ece" ? rec.val_ece_r1 : -rec.val_recall1;
    const bool improved = score < best_score;
    if (improved) best_score = score, result.best_epoch = epoch;
    nlohmann::ordered_json extra;
    extra["preset"] = to_json(opt.preset);
    extra["teacher"] = fs::absolute(opt.teacher).string();
    extra["student_loss"] = to_string(form);
    extra["select_by"] = opt.select_by;
    extra["seed"] = opt.seed;
    extra["epoch"] = epoch;
    extra["learning_rate"] = lr;
    extra["best_epoch"] = result.best_epoch;
    extra["best_score"] = best_score;
    extra["metrics"] = {{"val_recall@1", rec.val_recall1},
                        {"val_ece_recall@1", rec.val_ece_r1},
                        {"loss", rec.loss}};
    extra["curves"] = curves_json(result.epochs);
    if (improved) save_model(net, info, best, extra);
    write_atomically(optim_file,
                     [&](const fs::path& tmp) { torch::save(optimizer, tmp.string()); });
    save_model(net, info, last, extra);
    write_text_atomically(opt.out_dir / "curves.json", curves_json(result.epochs).dump(2) + "\n");
    lr *= opt.preset.lr_decay;
    for (auto& g : optimizer.param_groups())
      static_cast<torch::optim::AdamOptions&>(g.options()).lr(lr);
  }
  result.best_checkpoint = best;
  result.last_checkpoint = last;
  return result;
}

}  // namespace stun
