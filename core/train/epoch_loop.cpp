#include "core/train/epoch_loop.h"

#include <chrono>

#include "core/dist/world.h"
#include "core/model/device.h"
#include "core/train/steps.h"
#include "core/util/clock.h"
#include "core/util/error.h"
#include "core/util/threads.h"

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
  use_channels_last(*net);    // likewise: Adam's state follows the layout
  torch::optim::Adam optimizer(trainable_parameters(*net),
                               torch::optim::AdamOptions(lr).weight_decay(config_.weight_decay));
  if (start.resuming) run_.load_optimizer(optimizer);
  set_learning_rate(optimizer, lr);
  World& world = World::get();
  if (world.active()) {
    // Every rank starts where rank 0 does: the same settings and the same
    // point to resume from (a mismatch is refused), and rank 0's weights.
    world.check_same(last_sidecar.dump(1) + "\nfirst epoch: " + std::to_string(start.epoch),
                     "training settings");
    std::vector<torch::Tensor> state;
    for (auto& p : net->parameters()) state.push_back(p);
    for (auto& b : net->buffers()) state.push_back(b);
    world.broadcast(state, 0, "the weights' broadcast from rank 0");
  }
  const auto stop_requested = [&ctx] { return ctx.stop && ctx.stop(); };
  // A data-parallel job's communication, per epoch's steps: distributed.json.
  nlohmann::ordered_json job_costs;
  if (world.active()) {
    job_costs["world_size"] = world.size();
    job_costs["backend"] = world.config().backend;
    job_costs["threads_per_rank"] = thread_count();
    job_costs["epochs"] = nlohmann::ordered_json::array();
  }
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
    // Every rank mined (or drew) the same items for the epoch.
    world.check_same("epoch " + std::to_string(epoch) + ": " + std::to_string(n) + " items",
                     "epochs");
    const int64_t bs = trainer.batch_size();
    const std::string stage =
        "epoch " + std::to_string(epoch + 1) + "/" + std::to_string(config_.epochs);
    const std::map<std::string, World::Cost> costs_before = world.costs();
    const int64_t steps_before = steps;
    try {
      phase = std::chrono::steady_clock::now();
      if (b0 < n) trainer.start_batches(b0);
      for (; b0 < n; b0 += bs) {
        // Several ranks stop together, after the step a stop was asked in.
        if (!world.active()) ctx.check_stop();
        ctx.report(stage, double(b0), double(n),
                   steps > 0 ? "loss " + format_loss(loss_sum / double(steps)) : "");
        const StepOutcome step = synchronised_step(optimizer, trainer.batch_loss(b0),
                                                   world.active() && stop_requested());
        loss_sum += step.loss;
        ++steps;
        if (step.stop) {
          b0 += bs;
          throw Cancelled();
        }
      }
      steps_seconds = seconds_since(phase);
      if (world.active()) {
        nlohmann::ordered_json e;
        e["epoch"] = epoch;
        e["steps"] = steps - steps_before;
        e["seconds_steps"] = steps_seconds;
        nlohmann::ordered_json by_step = nlohmann::ordered_json::object();
        for (const auto& [what, cost] : world.costs()) {
          const auto before = costs_before.find(what);
          const World::Cost was = before == costs_before.end() ? World::Cost{} : before->second;
          if (cost.calls == was.calls) continue;
          by_step[what] = {{"calls", cost.calls - was.calls},
                           {"bytes", cost.bytes - was.bytes},
                           {"seconds", cost.seconds - was.seconds}};
        }
        e["collectives"] = by_step;
        job_costs["epochs"].push_back(e);
      }
      phase = std::chrono::steady_clock::now();
      trainer.validate(ctx);
      validation_seconds = seconds_since(phase);
    } catch (const std::exception& e) {
      // Save where this epoch stands; --resume continues at batch b0
      // (b0 = n: at validation) with the trainer's state as it returns it.
      // A rank that failed mid-step leaves the weights before the step:
      // rank 0 (which writes) saves them so, and --resume retries batch b0.
      const bool cancelled = dynamic_cast<const Cancelled*>(&e) != nullptr;
      const bool peer_failed = dynamic_cast<const DistributedFailure*>(&e) != nullptr;
      if (!cancelled && !peer_failed) throw;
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
    if (world.active()) run_.save_job_costs(job_costs);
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
