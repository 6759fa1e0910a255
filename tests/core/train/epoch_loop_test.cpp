// The one epoch loop (core/train/epoch_loop.h) with a trainer of its own:
// a small net pulled towards zero on random inputs. Checked: the learning
// rate decays once per epoch, early stopping ends the run after the
// verdict's epoch, every epoch writes last.pt and curves.json (best.pt when
// improved), and an interrupt mid-epoch saves where it stands so that
// --resume continues at the same batch with the trainer's own state and
// ends with the result of an uninterrupted run. The epoch's time is broken
// down into its phases; curves resumed from an earlier version take new
// series; and the shared step functions (core/train/steps.h) compute the
// trainers' losses.

#include <QTemporaryDir>
#include <QtTest>

#include <atomic>
#include <cmath>
#include <filesystem>

#include "core/model/losses.h"
#include "core/train/epoch_loop.h"
#include "core/train/steps.h"
#include "core/util/error.h"

using namespace stun;
namespace fs = std::filesystem;

namespace {

class TinyTrainer : public EpochTrainer {
 public:
  TinyTrainer(PlaceNet& net, int64_t items) : net_(net), items_(items) {}

  int stop_at_epoch = -1;                // verdict says stop after this epoch
  int64_t interrupt_before = -1;         // asks to stop before this batch of epoch 1
  std::atomic<bool>* stop = nullptr;     // the job's stop flag
  std::vector<double> learning_rates;    // per recorded epoch
  std::vector<double> losses;            // per recorded epoch
  std::vector<EpochTotals> totals;       // per recorded epoch
  std::vector<int64_t> batches_trained;  // b0 of every batch, in order
  nlohmann::json seen_partial;           // begin_epoch's last non-null partial
  int64_t token = 0;                     // trainer state saved in the partial record

  int64_t begin_epoch(int epoch, const nlohmann::json& partial, const JobContext&) override {
    epoch_ = epoch;
    if (!partial.is_null()) {
      seen_partial = partial;
      token = partial.at("token").get<int64_t>();
    }
    net_->train();
    return items_;
  }
  int64_t batch_size() const override { return 4; }
  torch::Tensor batch_loss(int64_t b0) override {
    if (epoch_ == 1 && b0 == interrupt_before && stop) stop->store(true);
    batches_trained.push_back(b0);
    token += b0;
    torch::manual_seed(uint64_t(1000 * epoch_ + b0));
    const torch::Tensor x = torch::rand({2, 3, 32, 32});
    return net_->forward(x).mu.pow(2).sum();
  }
  void validate(const JobContext& ctx) override { ctx.check_stop(); }
  nlohmann::ordered_json interrupted(int64_t) override { return {{"token", token}}; }
  std::vector<std::pair<std::string, double>> record(const EpochTotals& t) override {
    learning_rates.push_back(t.learning_rate);
    losses.push_back(t.loss);
    totals.push_back(t);
    return {{"epoch", t.epoch}, {"loss", t.loss}, {"learning_rate", t.learning_rate}};
  }
  EpochVerdict verdict(const EpochTotals& t, const EpochCurves&) override {
    EpochVerdict v;
    v.sidecar["epoch"] = t.epoch;
    v.sidecar["learning_rate"] = t.learning_rate;
    v.improved = t.epoch == 0;
    v.stop = t.epoch == stop_at_epoch;
    v.resume = {{"token_at_end", token}};
    return v;
  }

 private:
  PlaceNet& net_;
  int64_t items_;
  int epoch_ = 0;
};

PlaceNet tiny_net() {
  torch::manual_seed(3);
  PlaceNetOptions o;
  o.arch = BackboneArch::kSmall;
  return PlaceNet(o);
}

ModelInfo tiny_info(const PlaceNet& net) {
  ModelInfo info;
  info.net = net->options();
  info.input_size = 32;
  info.kind = "teacher";
  return info;
}

// Epoch 0 of a fresh run at learning rate `lr`.
EpochStart fresh_start(double lr) {
  EpochStart s;
  s.learning_rate = lr;
  s.last_sidecar = {
      {"epoch", -1}, {"learning_rate", 2 * lr}, {"curves", nlohmann::ordered_json::object()}};
  return s;
}

}  // namespace

class EpochLoopTest : public QObject {
  Q_OBJECT
  QTemporaryDir dir_;

 private Q_SLOTS:
  void decaysSavesAndStopsEarly() {
    const fs::path out = fs::path(dir_.path().toStdString()) / "early";
    const TrainingRun run(out, "test");
    PlaceNet net = tiny_net();
    TinyTrainer t(net, 10);
    t.stop_at_epoch = 2;
    const EpochLoop loop(run, {6, 0.5, 0.0, "next_item"});
    const EpochCurves curves = loop.run(t, net, tiny_info(net), fresh_start(0.01), {});
    QCOMPARE(t.learning_rates, std::vector<double>({0.01, 0.005, 0.0025}));  // stopped after 3
    QCOMPARE(curves.size(), size_t(3));
    QCOMPARE(t.batches_trained.size(), size_t(3 * 3));  // 10 items in batches of 4
    QVERIFY(fs::exists(run.best()) && fs::exists(run.last()) && fs::exists(out / "curves.json"));
    const LoadedModel last = run.load_last();
    QCOMPARE(last.info.sidecar.at("epoch").get<int>(), 2);
    QCOMPARE(last.info.sidecar.at("curves").at("learning_rate").size(), size_t(3));
    QVERIFY(last.info.sidecar.contains("token_at_end"));  // resume-only fields in last.pt
    const LoadedModel best = load_model(run.best());
    QCOMPARE(best.info.sidecar.at("epoch").get<int>(), 0);  // improved only at epoch 0
    QVERIFY(!best.info.sidecar.contains("token_at_end"));
  }

  void theEpochsTimeIsBrokenDownIntoItsPhases() {
    const fs::path out = fs::path(dir_.path().toStdString()) / "phases";
    PlaceNet net = tiny_net();
    TinyTrainer t(net, 10);
    const TrainingRun run(out, "test");
    const EpochLoop loop(run, {2, 0.5, 0.0, "next_item"});
    loop.run(t, net, tiny_info(net), fresh_start(0.01), {});
    QCOMPARE(t.totals.size(), size_t(2));
    for (const EpochTotals& e : t.totals) {
      QVERIFY(e.prepare_seconds >= 0 && e.validation_seconds >= 0);
      QVERIFY(e.steps_seconds > 0);  // three batches of a real net
      const double phases = e.prepare_seconds + e.steps_seconds + e.validation_seconds;
      QVERIFY2(phases <= e.seconds + 1e-6,
               qPrintable(QString("%1 > %2").arg(phases).arg(e.seconds)));
      QVERIFY(phases > 0.5 * e.seconds);  // the phases are most of the epoch
    }
  }

  void curvesResumedFromAnEarlierVersionGainNewSeries() {
    EpochCurves c;
    c.add({{"epoch", 0}, {"loss", 1.0}});
    c.add({{"epoch", 1}, {"loss", 0.5}, {"seconds_steps", 2.0}});
    QCOMPARE(c.size(), size_t(2));
    QCOMPARE(c.series().size(), size_t(3));
    QVERIFY(std::isnan(c.at("seconds_steps", 0)));
    QCOMPARE(c.at("seconds_steps", 1), 2.0);
    QCOMPARE(c.at_or("seconds_steps", 1, -1.0), 2.0);
    QCOMPARE(c.at_or("seconds_cache", 1, -1.0), -1.0);
    QCOMPARE(c.at_or("loss", 7, -1.0), -1.0);
    // A row that lacks a series the curves already have is still refused.
    QVERIFY_THROWS_EXCEPTION(std::logic_error, c.add({{"epoch", 2}, {"loss", 0.1}}));
    // And the JSON round trip, through text (JSON writes NaN as null), keeps the gap.
    const auto text = c.to_json().dump();
    QVERIFY2(text.find("null") != std::string::npos, text.c_str());
    const EpochCurves back = EpochCurves::from_json(nlohmann::ordered_json::parse(text), "test");
    QCOMPARE(back.series().size(), size_t(3));
    QVERIFY(std::isnan(back.at("seconds_steps", 0)));
    QCOMPARE(back.at("seconds_steps", 1), 2.0);
    QVERIFY_THROWS_EXCEPTION(
        StunError,
        EpochCurves::from_json(nlohmann::ordered_json::parse(R"({"loss": ["x"]})"), "t"));
  }

  void theTupleLossMasksTheEmptyNegativeSlots() {
    PlaceNet net = tiny_net();
    net->eval();  // the same outputs for both forwards
    torch::manual_seed(5);
    const torch::Tensor q = torch::rand({2, 3, 32, 32});
    const torch::Tensor db = torch::rand({2 * 4, 3, 32, 32});  // positive + 3 slots per tuple
    TupleBatchSpec spec;
    spec.negatives_per_tuple = 3;
    spec.margin = 0.3;
    QCOMPARE(images_per_tuple(spec), int64_t(4));
    const std::vector<int64_t> negatives{3, 1};
    const double got = tuple_batch_loss(net, q, db, negatives, spec).item<double>();
    // By hand: the second tuple's last two slots are padding.
    const torch::Tensor mu_q = net->forward(q).mu;
    const torch::Tensor mu_db = net->forward(db).mu.view({2, 4, -1});
    auto d = [](const torch::Tensor& x, const torch::Tensor& y) {
      return (x - y + 1e-6).norm(2, -1).item<double>();
    };
    double want = 0;
    for (int64_t t = 0; t < 2; ++t) {
      double sum = 0;
      const double dp = d(mu_q[t], mu_db[t][0]);
      for (int64_t n = 0; n < negatives[size_t(t)]; ++n)
        sum += std::max(0.0, dp - d(mu_q[t], mu_db[t][1 + n]) + 0.3);
      want += sum / double(negatives[size_t(t)]) / 2;
    }
    QVERIFY2(std::abs(got - want) < 1e-5, qPrintable(QString("%1 vs %2").arg(got).arg(want)));
    // Wrong shapes are a programming error, refused before anything is read.
    QVERIFY_THROWS_EXCEPTION(std::logic_error,
                             tuple_batch_loss(net, q, db.narrow(0, 0, 6), negatives, spec));
    QVERIFY_THROWS_EXCEPTION(std::logic_error, tuple_batch_loss(net, q, db, {3}, spec));
  }

  void theOptimizerStepTrainsOnlyWhatIsTrainable() {
    PlaceNet net = tiny_net();
    net->train();
    torch::optim::Adam opt(trainable_parameters(*net), torch::optim::AdamOptions(1e-2));
    const torch::Tensor bn_weight = net->backbone[1]->named_parameters()["weight"].clone();
    const torch::Tensor conv = net->backbone[0]->named_parameters()["weight"].clone();
    torch::manual_seed(6);
    const torch::Tensor x = torch::rand({4, 3, 32, 32});
    const torch::Tensor mu_t = torch::nn::functional::normalize(
        torch::rand({4, net->dim()}), torch::nn::functional::NormalizeFuncOptions().dim(1));
    // A teacher has no variance head: the student loss needs one.
    PlaceNetOptions so = net->options();
    so.has_variance = true;
    torch::manual_seed(3);
    PlaceNet student(so);
    student->train();
    torch::optim::Adam sopt(trainable_parameters(*student), torch::optim::AdamOptions(1e-2));
    const torch::Tensor loss =
        student_batch_loss(student, x, mu_t, StudentLossForm::kReference, TeacherLoss::kTriplet);
    const double value = loss.item<double>();
    QCOMPARE(optimizer_step(sopt, loss), value);
    QVERIFY(std::isfinite(value) && value > 0);
    // On the teacher: a step moves the convolutions, not the frozen BatchNorm affine.
    const torch::Tensor l = net->forward(x).mu.sub(mu_t).pow(2).sum();
    optimizer_step(opt, l);
    QVERIFY(!torch::equal(net->backbone[0]->named_parameters()["weight"], conv));
    QVERIFY(torch::equal(net->backbone[1]->named_parameters()["weight"], bn_weight));
  }

  void interruptMidEpochResumesAtTheSameBatch() {
    const fs::path root = dir_.path().toStdString();
    // The uninterrupted run.
    std::vector<double> whole_losses;
    int64_t whole_token = 0;
    std::vector<float> whole_weights;
    {
      const TrainingRun run(root / "whole", "test");
      PlaceNet net = tiny_net();
      TinyTrainer t(net, 12);
      EpochLoop(run, {3, 0.5, 0.0, "next_item"}).run(t, net, tiny_info(net), fresh_start(0.01), {});
      whole_losses = t.losses;
      whole_token = t.token;
      const torch::Tensor w = trainable_parameters(*net).front().contiguous();
      whole_weights.assign(w.data_ptr<float>(), w.data_ptr<float>() + w.numel());
    }
    // Interrupted during the second batch of epoch 1 (stopping at the check
    // before the third), then resumed.
    const TrainingRun run(root / "cut", "test");
    const EpochLoop loop(run, {3, 0.5, 0.0, "next_item"});
    std::atomic<bool> stop{false};
    JobContext ctx;
    ctx.stop = [&] { return stop.load(); };
    {
      PlaceNet net = tiny_net();
      TinyTrainer t(net, 12);
      t.interrupt_before = 4;
      t.stop = &stop;
      QVERIFY_THROWS_EXCEPTION(Cancelled, loop.run(t, net, tiny_info(net), fresh_start(0.01), ctx));
    }
    const LoadedModel saved = run.load_last();
    const auto& p = saved.info.sidecar.at("partial");
    QCOMPARE(p.at("epoch").get<int>(), 1);
    QCOMPARE(p.at("next_item").get<int64_t>(), int64_t(8));  // stopped at the next check
    QCOMPARE(p.at("steps").get<int64_t>(), int64_t(2));
    QCOMPARE(p.at("token").get<int64_t>(), int64_t(12 + 0 + 4));
    QCOMPARE(p.at("learning_rate").get<double>(), 0.005);
    QVERIFY(p.contains("loss_sum") && p.contains("seconds") && p.contains("token"));
    stop = false;
    PlaceNet net = tiny_net();
    TinyTrainer t(net, 12);
    ResumePoint r = loop.resume({});
    QCOMPARE(r.start.epoch, 1);
    QCOMPARE(r.start.learning_rate, 0.005);
    QCOMPARE(r.start.curves.size(), size_t(1));
    QVERIFY(r.start.resuming && !r.start.partial.is_null());
    QVERIFY(!r.start.last_sidecar.contains("partial"));
    net = r.last.net;
    t.losses = {r.start.curves.at("loss", 0)};
    const EpochCurves curves = loop.run(t, net, tiny_info(net), std::move(r.start), ctx);
    QCOMPARE(curves.size(), size_t(3));  // the resumed epochs and the one before
    QCOMPARE(t.seen_partial.at("token").get<int64_t>(), p.at("token").get<int64_t>());
    QCOMPARE(t.batches_trained.front(), int64_t(8));  // no batch of epoch 1 twice
    QCOMPARE(t.token, whole_token);
    QCOMPARE(t.losses.size(), whole_losses.size());
    for (size_t i = 0; i < whole_losses.size(); ++i)
      QVERIFY2(
          std::abs(t.losses[i] - whole_losses[i]) <= 1e-6 * std::abs(whole_losses[i]),
          qPrintable(
              QString("epoch %1: %2 against %3").arg(i).arg(t.losses[i]).arg(whole_losses[i])));
    const torch::Tensor w = trainable_parameters(*net).front().contiguous();
    QCOMPARE(std::vector<float>(w.data_ptr<float>(), w.data_ptr<float>() + w.numel()),
             whole_weights);
  }

  void aDamagedPartialRecordNamesTheSidecar() {
    const fs::path out = fs::path(dir_.path().toStdString()) / "cut";
    LoadedModel m = load_model(out / "last.pt");
    nlohmann::ordered_json side = m.info.sidecar;
    side["partial"] = {{"epoch", 1}};  // no learning rate
    ModelInfo info = m.info;
    save_model(m.net, info, out / "last.pt", side);
    const TrainingRun run(out, "test");
    const EpochLoop loop(run, {3, 0.5, 0.0, "next_item"});
    try {
      loop.resume({});
      QFAIL("no error");
    } catch (const StunError& e) {
      QVERIFY2(std::string(e.what()).find("last.pt") != std::string::npos &&
                   std::string(e.what()).find("cannot resume") != std::string::npos,
               e.what());
    }
  }
};

QTEST_GUILESS_MAIN(EpochLoopTest)
#include "epoch_loop_test.moc"
