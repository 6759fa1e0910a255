#include "core/train/epoch_loop.h"

#include <chrono>

#include "core/model/device.h"
#include "core/train/steps.h"
#include "core/util/clock.h"
#include "core/util/error.h"

namespace stun {

EpochLoop::EpochLoop(const TrainingRun& run, EpochLoopConfig config)
    : run_(run), config_(std::move(config)) {}

ResumePoint EpochLoop::resume(
    const std::function<void(const nlohmann::json& sidecar)>& read_state) const {
  ResumePoint r;
  r.last = run_.load_last();
  try {
    const auto& s = r.last.info.sidecar;
    EpochStart& start = r.start;
    start.epoch = s.at("epoch").get<int>() + 1;
    start.learning_rate = s.at("learning_rate").get<double>() * config_.lr_decay;
    start.curves = EpochCurves::from_json(s.at("curves"), run_.last().string());
    if (read_state) read_state(s);
    if (s.contains("partial")) {
      start.partial = s.at("partial");
      start.epoch = start.partial.at("epoch").get<int>();
      start.learning_rate = start.partial.at("learning_rate").get<double>();
    }
    start.last_sidecar = s;
    start.last_sidecar.erase("partial");
    start.resuming = true;
  } catch (const nlohmann::json::exception& e) {
    throw StunError(sidecar_path(run_.last()).string() + ": cannot resume: " + e.what());
  }
  return r;
}

EpochCurves EpochLoop::run(EpochTrainer& trainer, PlaceNet& net, const ModelInfo& info,
                           EpochStart start, const JobContext& ctx) const {
  double lr = start.learning_rate;
  EpochCurves& curves = start.curves;
  nlohmann::ordered_json& last_sidecar = start.last_sidecar;
  nlohmann::json& partial = start.partial;
  net->to(compute_device());  // before the optimizer takes its parameters
  torch::optim::Adam optimizer(trainable_parameters(*net),
                               torch::optim::AdamOptions(lr).weight_decay(config_.weight_decay));
  if (start.resuming) run_.load_optimizer(optimizer);
  set_learning_rate(optimizer, lr);
  for (int epoch = start.epoch; epoch < config_.epochs; ++epoch) {
    const auto t0 = std::chrono::steady_clock::now();
    ctx.check_stop();
    int64_t b0 = 0, steps = 0;
    double loss_sum = 0, seconds_before = 0;
    nlohmann::json trainer_partial;
    if (!partial.is_null()) {
      // An interrupted epoch: its progress as saved.
      try {
        b0 = partial.at(config_.next_key).get<int64_t>();
        steps = partial.at("steps").get<int64_t>();
        loss_sum = partial.at("loss_sum").get<double>();
        seconds_before = partial.at("seconds").get<double>();
      } catch (const nlohmann::json::exception& e) {
        throw StunError(sidecar_path(run_.last()).string() +
                        ": cannot resume the interrupted epoch: " + e.what());
      }
      trainer_partial = std::move(partial);
      partial = nullptr;
    }
    auto phase = std::chrono::steady_clock::now();
    double prepare_seconds = 0, steps_seconds = 0, validation_seconds = 0;
    const int64_t n = trainer.begin_epoch(epoch, trainer_partial, ctx);
    prepare_seconds = seconds_since(phase);
    const int64_t bs = trainer.batch_size();
    const std::string stage =
        "epoch " + std::to_string(epoch + 1) + "/" + std::to_string(config_.epochs);
    try {
      phase = std::chrono::steady_clock::now();
      if (b0 < n) trainer.start_batches(b0);
      for (; b0 < n; b0 += bs) {
        ctx.check_stop();
        ctx.report(stage, double(b0), double(n),
                   steps > 0 ? "loss " + format_loss(loss_sum / double(steps)) : "");
        loss_sum += optimizer_step(optimizer, trainer.batch_loss(b0));
        ++steps;
      }
      steps_seconds = seconds_since(phase);
      phase = std::chrono::steady_clock::now();
      trainer.validate(ctx);
      validation_seconds = seconds_since(phase);
    } catch (const Cancelled&) {
      // Save where this epoch stands; --resume continues at batch b0
      // (b0 = n: at validation) with the trainer's state as it returns it.
      nlohmann::ordered_json p;
      p["epoch"] = epoch;
      p["learning_rate"] = lr;
      p[config_.next_key] = b0;
      p["steps"] = steps;
      p["loss_sum"] = loss_sum;
      p["seconds"] = seconds_before + seconds_since(t0);
      const nlohmann::ordered_json own = trainer.interrupted(b0);
      for (const auto& [k, v] : own.items()) p[k] = v;
      run_.save_partial(net, info, optimizer, last_sidecar, p);
      throw;
    }
    EpochTotals totals;
    totals.epoch = epoch;
    totals.loss = steps > 0 ? loss_sum / double(steps) : 0.0;
    totals.items = n;
    totals.learning_rate = lr;
    totals.seconds = seconds_before + seconds_since(t0);
    totals.prepare_seconds = prepare_seconds;
    totals.steps_seconds = steps_seconds;
    totals.validation_seconds = validation_seconds;
    curves.add(trainer.record(totals));
    const EpochVerdict v = trainer.verdict(totals, curves);
    run_.save_epoch(net, info, optimizer, v.sidecar, v.resume, v.improved, curves);
    last_sidecar = v.sidecar;
    last_sidecar["curves"] = curves.to_json();
    for (const auto& [k, x] : v.resume.items()) last_sidecar[k] = x;
    trainer.epoch_saved();
    if (v.stop) break;
    lr *= config_.lr_decay;
    set_learning_rate(optimizer, lr);
  }
  return std::move(start.curves);
}

}  // namespace stun
