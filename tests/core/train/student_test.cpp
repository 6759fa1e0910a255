// Student training on the tiny synthetic city from a briefly trained
// teacher: both loss forms train, the student starts from the teacher's
// initial weights by default (from the trained teacher on request),
// selection by ECE keeps a best checkpoint among the converged epochs, the
// collapse warning and the per-epoch spread are recorded, resuming
// reproduces the uninterrupted run, and a student given as teacher is
// refused.

#include <QTemporaryDir>
#include <QtTest>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "core/io/structure_file.h"
#include "core/train/model_file.h"
#include "core/train/student.h"
#include "core/train/teacher.h"
#include "core/util/error.h"
#include "tests/support/tiny_city.h"

using namespace stun;
namespace fs = std::filesystem;

class StudentTest : public QObject {
  Q_OBJECT
  QTemporaryDir dir_;
  fs::path root_;

  void splits(PlaceDataset& train, PlaceDataset& val) {
    train = testing::tiny_city_split(root_ / "city", "train");
    val = testing::tiny_city_split(root_ / "city", "val");
  }

  StudentTrainOptions options(const std::string& out, int epochs,
                              const std::string& form = "reference") {
    StudentTrainOptions o;
    splits(o.train, o.val);
    o.teacher = root_ / "teacher/best.pt";
    o.preset = preset_by_name("tiny");
    o.preset.student_epochs = epochs;
    o.loss_form = form;
    o.out_dir = root_ / out;
    o.seed = 9;
    o.max_steps_per_epoch = 3;
    return o;
  }

  static torch::Tensor output_of(const fs::path& ckpt) {
    LoadedModel m = load_model(ckpt);
    m.net->eval();
    c10::InferenceMode guard;
    torch::manual_seed(0);
    const PlaceOutput o = m.net->forward(torch::randn({2, 3, 64, 64}));
    return torch::cat({o.mu, o.s}, 1).clone();
  }

 private Q_SLOTS:
  void initTestCase() {
    root_ = dir_.path().toStdString();
    testing::make_tiny_city(root_ / "city", 80, 30, 1);
    TeacherTrainOptions t;
    splits(t.train, t.val);
    t.preset = preset_by_name("tiny");
    t.preset.epochs = 1;
    t.out_dir = root_ / "teacher";
    t.max_steps_per_epoch = 2;
    train_teacher(t);
  }

  void trainsAndResumes() {
    const StudentTrainResult full = train_student(options("full", 2));
    QCOMPARE(full.epochs.size(), size_t(2));
    for (const auto& e : full.epochs) {
      QVERIFY(std::isfinite(e.loss));
      QVERIFY(e.val_ece_r1 >= 0.0 && e.val_ece_r1 <= 1.0);
      QVERIFY(e.sigma_sq_min > 0.0 && e.sigma_sq_min <= e.sigma_sq_mean &&
              e.sigma_sq_mean <= e.sigma_sq_max);
      qInfo("epoch %d: loss %.4f, val recall@1 %.3f, ECE_r@1 %.3f, sigma^2 %.3g..%.3g", e.epoch,
            e.loss, e.val_recall1, e.val_ece_r1, e.sigma_sq_min, e.sigma_sq_max);
    }
    QVERIFY(full.best_epoch >= 0);
    QVERIFY(fs::exists(root_ / "full/best.pt"));
    const LoadedModel best = load_model(root_ / "full/best.pt");
    QCOMPARE(best.info.kind, std::string("stun"));
    QVERIFY(best.info.net.has_variance);
    QCOMPARE(best.info.sidecar["select_by"].get<std::string>(), std::string("ece"));
    // Best by ECE: the kept epoch has the lowest validation ECE of the
    // epochs within 0.01 of the best validation recall@1.
    double top = 0, lowest = 1e9;
    for (const auto& e : full.epochs) top = std::max(top, e.val_recall1);
    for (const auto& e : full.epochs)
      if (e.val_recall1 >= top - 0.01) lowest = std::min(lowest, e.val_ece_r1);
    QCOMPARE(full.epochs[size_t(full.best_epoch)].val_ece_r1, lowest);
    // best.pt is that epoch's checkpoint, and its candidate file is kept.
    QCOMPARE(best.info.sidecar["epoch"].get<int>(), full.best_epoch);
    QVERIFY(fs::exists(root_ / "full/candidates" /
                       ("epoch_00" + std::to_string(full.best_epoch + 1) + ".pt")));
    // The per-epoch record: ECE and the uncertainty's spread, in curves.json.
    const auto curves = nlohmann::json::parse(std::ifstream(root_ / "full/curves.json"));
    QCOMPARE(curves["ece_recall@1"].size(), size_t(2));
    QCOMPARE(curves["uncertainty_spread"].size(), size_t(2));
    QCOMPARE(curves["uncertainty_spread"][1].get<double>(), full.epochs[1].spread);
    QVERIFY(full.epochs[1].spread >= 0);

    train_student(options("split", 1));
    StudentTrainOptions r = options("split", 2);
    r.resume = true;
    const StudentTrainResult resumed = train_student(r);
    QCOMPARE(resumed.epochs.size(), size_t(2));
    QCOMPARE(resumed.epochs[1].loss, full.epochs[1].loss);
    QVERIFY(torch::allclose(output_of(root_ / "full/last.pt"), output_of(root_ / "split/last.pt"),
                            1e-6, 1e-7));
  }

  void interruptedMidEpochResumes() {
    const StudentTrainResult full = train_student(options("full2", 2));
    StudentTrainOptions o = options("cut", 2);
    int steps_seen = 0;
    JobContext ctx;
    ctx.progress = [&](const Progress& p) {
      if (p.stage.rfind("epoch 2/", 0) == 0) ++steps_seen;
    };
    ctx.stop = [&] { return steps_seen >= 2; };  // after two steps of the second epoch
    QVERIFY_THROWS_EXCEPTION(Cancelled, train_student(o, ctx));
    const auto side = nlohmann::json::parse(std::ifstream(root_ / "cut/last.pt.json"));
    QVERIFY(side.contains("partial"));
    QCOMPARE(side["partial"]["epoch"].get<int>(), 1);
    QCOMPARE(side["partial"]["next_image"].get<int64_t>(), 2 * o.preset.student_batch_size);
    o.resume = true;
    const StudentTrainResult resumed = train_student(o);
    QCOMPARE(resumed.epochs.size(), size_t(2));
    QCOMPARE(resumed.epochs[1].loss, full.epochs[1].loss);
    QVERIFY(torch::allclose(output_of(root_ / "full2/last.pt"), output_of(root_ / "cut/last.pt"),
                            1e-6, 1e-7));
  }

  // The variance head starts inside the released loss's clamp (s ~ 0.04),
  // so one step moves it: the head's parameters differ from the start.
  void varianceHeadReceivesGradient() {
    const StudentTrainResult r = train_student(options("grad", 1));
    QCOMPARE(r.epochs.size(), size_t(1));
    LoadedModel m = load_model(root_ / "grad/last.pt");
    const torch::Tensor bias = m.net->var_head[0]->as<torch::nn::Linear>()->bias;
    const double start = std::log(0.04 / 0.96);
    QVERIFY2((bias - start).abs().max().item<double>() > 1e-5,
             "the variance head's bias did not move: no gradient reached it");
  }

  void gaussianNllForm() {
    const StudentTrainResult g = train_student(options("nll", 1, "gaussian-nll"));
    QCOMPARE(g.epochs.size(), size_t(1));
    QVERIFY(std::isfinite(g.epochs[0].loss));
    QCOMPARE(load_model(root_ / "nll/last.pt").info.net.variance_activation,
             VarianceActivation::kIdentity);
  }

  // The default student starts where the teacher started (its seeded random
  // initialisation here), not at the trained teacher; "trained-teacher"
  // starts at the trained weights. A vanishing learning rate keeps the
  // weights where they started.
  void startsFromTheTeachersInitialWeights() {
    auto params = [](PlaceNet& net) {
      std::vector<std::pair<std::string, torch::Tensor>> out;
      for (const auto& p : net->named_parameters())
        if (p.key().rfind("var_head", 0) != 0) out.emplace_back(p.key(), p.value().detach());
      return out;
    };
    auto max_diff = [&](PlaceNet& a, PlaceNet& b) {
      const auto pa = params(a), pb = params(b);
      double d = 0;
      for (size_t i = 0; i < pa.size(); ++i) {
        if (pa[i].first != pb[i].first) qFatal("parameter order differs: %s", pa[i].first.c_str());
        d = std::max(d, (pa[i].second - pb[i].second).abs().max().item<double>());
      }
      return d;
    };
    LoadedModel teacher = load_model(root_ / "teacher/best.pt");
    torch::manual_seed(teacher.info.sidecar["seed"].get<uint64_t>());
    PlaceNet untrained(teacher.info.net);
    QVERIFY2(max_diff(untrained, teacher.net) > 1e-3, "the teacher did not train");

    StudentTrainOptions o = options("init", 1);
    o.preset.student_learning_rate = 1e-12;
    const StudentTrainResult r = train_student(o);
    QVERIFY2(r.init.find("random initialisation (seed 1)") != std::string::npos, r.init.c_str());
    LoadedModel s = load_model(root_ / "init/last.pt");
    QVERIFY(max_diff(s.net, untrained) < 1e-7);
    QCOMPARE(s.info.sidecar["init"].get<std::string>(), r.init);

    o = options("init_trained", 1);
    o.preset.student_learning_rate = 1e-12;
    o.init = "trained-teacher";
    train_student(o);
    LoadedModel t = load_model(root_ / "init_trained/last.pt");
    QVERIFY(max_diff(t.net, teacher.net) < 1e-7);

    o.init = "fine-tune";
    QVERIFY_THROWS_EXCEPTION(StunError, train_student(o));
  }

  // An epoch below the spread threshold carries the warning in its sidecar
  // and the result; above it, none.
  void collapseWarning() {
    StudentTrainOptions o = options("collapsed", 1);
    o.collapse_spread = 1e300;
    const StudentTrainResult c = train_student(o);
    QVERIFY(!c.warning.empty());
    QVERIFY(c.warning.find("collapsed") != std::string::npos);
    const LoadedModel best = load_model(c.best_checkpoint);
    QCOMPARE(best.info.sidecar["warning"].get<std::string>(), c.warning);

    o = options("spread", 1);
    o.collapse_spread = 0;
    const StudentTrainResult ok = train_student(o);
    QVERIFY(ok.warning.empty());
    QVERIFY(!load_model(ok.best_checkpoint).info.sidecar.contains("warning"));

    QVERIFY(collapse_warning(0.004).find("0.004") != std::string::npos);
    QVERIFY(collapse_warning(0.02).empty());
  }

  void refusesAStudentAsTeacher() {
    StudentTrainOptions o = options("bad", 1);
    o.teacher = root_ / "full/best.pt";
    QVERIFY_THROWS_EXCEPTION(StunError, train_student(o));
    o = options("bad", 1);
    o.select_by = "loss";
    QVERIFY_THROWS_EXCEPTION(StunError, train_student(o));
  }
};

QTEST_GUILESS_MAIN(StudentTest)
#include "student_test.moc"
