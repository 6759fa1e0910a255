// Teacher training on the tiny synthetic city, a few steps per epoch:
// checkpoints and curves are written, the loss is finite, and a run resumed
// after its first epoch, or interrupted in the middle of one, ends with the
// same weights as an uninterrupted one; bad images and empty splits.

#include <QTemporaryDir>
#include <QtTest>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "core/io/structure_file.h"
#include "core/synth/synth_job.h"
#include "core/train/model_file.h"
#include "core/train/teacher.h"
#include "core/util/error.h"
#include "tests/support/tiny_city.h"

using namespace stun;
namespace fs = std::filesystem;

namespace {
std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}
}  // namespace

class TeacherTest : public QObject {
  Q_OBJECT
  QTemporaryDir dir_;
  fs::path root_;

  TeacherTrainOptions options(const std::string& out, int epochs) {
    TeacherTrainOptions o;
    o.train = testing::tiny_city_split(root_ / "city", "train");
    o.val = testing::tiny_city_split(root_ / "city", "val");
    o.preset = preset_by_name("tiny");
    o.preset.epochs = epochs;
    o.preset.early_stopping_patience = 10;
    o.loss = "triplet";
    o.out_dir = root_ / out;
    o.seed = 3;
    o.max_steps_per_epoch = 2;
    return o;
  }

  static torch::Tensor output_of(const fs::path& ckpt) {
    LoadedModel m = load_model(ckpt);
    m.net->eval();
    c10::InferenceMode guard;
    torch::manual_seed(0);
    return m.net->forward(torch::randn({2, 3, 64, 64})).mu.clone();
  }

 private Q_SLOTS:
  void initTestCase() {
    root_ = dir_.path().toStdString();
    testing::make_tiny_city(root_ / "city", 120, 40, 1);
  }

  void trainsAndResumesToTheSameResult() {
    const TeacherTrainResult full = train_teacher(options("full", 2));
    QCOMPARE(full.epochs.size(), size_t(2));
    for (const auto& e : full.epochs) {
      QVERIFY(std::isfinite(e.loss));
      QVERIFY(e.tuples > 0);
      QVERIFY(e.val_recall1 >= 0.0 && e.val_recall1 <= 1.0);
      qInfo("epoch %d: loss %.4f, val recall@1 %.3f, %lld tuples, %lld skipped, %.1f s", e.epoch,
            e.loss, e.val_recall1, (long long)e.tuples, (long long)e.skipped, e.seconds);
    }
    QVERIFY(fs::exists(root_ / "full/best.pt"));
    QVERIFY(fs::exists(root_ / "full/last.pt.json"));
    QVERIFY(fs::exists(root_ / "full/curves.json"));
    QCOMPARE(full.epochs[1].learning_rate,
             full.epochs[0].learning_rate * preset_by_name("tiny").lr_decay);

    // One epoch, then resume to two: same weights as the uninterrupted run.
    train_teacher(options("split", 1));
    TeacherTrainOptions resume = options("split", 2);
    resume.resume = true;
    const TeacherTrainResult resumed = train_teacher(resume);
    QCOMPARE(resumed.epochs.size(), size_t(2));
    QCOMPARE(resumed.epochs[1].loss, full.epochs[1].loss);
    QVERIFY(torch::allclose(output_of(root_ / "full/last.pt"), output_of(root_ / "split/last.pt"),
                            1e-6, 1e-7));
  }

  // Ctrl-C in the middle of an epoch's steps: last.pt records where the epoch
  // stood, and --resume ends with the weights of the uninterrupted run.
  void interruptedMidEpochResumesToTheSameResult_data() {
    QTest::addColumn<QString>("loss");
    QTest::newRow("triplet") << "triplet";
    QTest::newRow("quadruplet") << "quadruplet";  // draws second negatives from the RNG
  }
  void interruptedMidEpochResumesToTheSameResult() {
    QFETCH(QString, loss);
    const std::string l = loss.toStdString();
    TeacherTrainOptions full_opt = options("full_" + l, 2);
    full_opt.loss = l;
    const TeacherTrainResult full = train_teacher(full_opt);
    TeacherTrainOptions o = options("cut_" + l, 2);
    o.loss = l;
    int steps_seen = 0;
    JobContext ctx;
    ctx.progress = [&](const Progress& p) {
      if (p.stage.rfind("epoch 2/", 0) == 0) ++steps_seen;
    };
    ctx.stop = [&] { return steps_seen >= 1; };  // after the second epoch's first step
    QVERIFY_THROWS_EXCEPTION(Cancelled, train_teacher(o, ctx));
    const fs::path cut = root_ / ("cut_" + l);
    const auto side = nlohmann::json::parse(std::ifstream(cut / "last.pt.json"));
    QVERIFY(side.contains("partial"));
    QCOMPARE(side["partial"]["epoch"].get<int>(), 1);
    QCOMPARE(side["partial"]["next_tuple"].get<int64_t>(), int64_t(o.preset.batch_size));
    o.resume = true;
    const TeacherTrainResult resumed = train_teacher(o);
    QCOMPARE(resumed.epochs.size(), size_t(2));
    QCOMPARE(resumed.epochs[1].loss, full.epochs[1].loss);
    QVERIFY(torch::allclose(output_of(root_ / ("full_" + l) / "last.pt"),
                            output_of(cut / "last.pt"), 1e-6, 1e-7));
    const auto done = nlohmann::json::parse(std::ifstream(cut / "last.pt.json"));
    QVERIFY(!done.contains("partial"));
  }

  // A missing and a damaged image: listed with their paths and training
  // stops, or (skip) trains without them and lists them in bad_images.txt.
  void badImagesStopOrAreSkipped() {
    TeacherTrainOptions o = options("badimg", 1);
    const fs::path missing = fs::path(o.train.db_root) / o.train.db_images[3];
    const fs::path damaged = fs::path(o.train.q_root) / o.train.q_images[5];
    const std::string missing_name = o.train.db_images[3];
    o.train.db_images[3] = "no/such/image.jpg";
    { std::ofstream(damaged, std::ios::binary | std::ios::trunc) << "not a jpeg"; }
    try {
      train_teacher(o);
      QFAIL("no error for a missing and a damaged image");
    } catch (const StunError& e) {
      const std::string m = e.what();
      QVERIFY2(m.find("no/such/image.jpg") != std::string::npos, m.c_str());
      QVERIFY2(m.find(damaged.string()) != std::string::npos, m.c_str());
      QVERIFY2(m.find("--skip-bad-images") != std::string::npos, m.c_str());
    }
    QVERIFY(!fs::exists(root_ / "badimg/last.pt"));
    o.skip_bad_images = true;
    const TeacherTrainResult r = train_teacher(o);
    QCOMPARE(r.bad_images.size(), size_t(2));
    QCOMPARE(r.epochs.size(), size_t(1));
    const std::string listed = slurp(root_ / "badimg/bad_images.txt");
    QVERIFY(listed.find("no/such/image.jpg") != std::string::npos);
    QVERIFY(listed.find(damaged.string()) != std::string::npos);
    (void)missing;
    (void)missing_name;
    // Put the damaged query back for the other tests.
    synth::SynthOptions again;
    again.out = root_ / "city";
    again.preset = "tiny";
    again.db_per_split = 120;
    again.queries_per_split = 40;
    synth::run_synth(again);
  }

  void emptySplitIsAnError() {
    TeacherTrainOptions o = options("empty", 1);
    o.train.q_images.clear();
    o.train.utm_q = MatrixD(0, 2);
    o.train.q_attributes.clear();
    try {
      train_teacher(o);
      QFAIL("no error for a split without queries");
    } catch (const StunError& e) {
      QVERIFY2(std::string(e.what()).find("has no queries") != std::string::npos, e.what());
    }
  }

  void badInput() {
    TeacherTrainOptions o = options("bad", 1);
    o.loss = "hinge";
    QVERIFY_THROWS_EXCEPTION(StunError, train_teacher(o));
    o = options("bad", 1);
    o.resume = true;
    QVERIFY_THROWS_EXCEPTION(StunError, train_teacher(o));  // nothing to resume
  }
};

QTEST_GUILESS_MAIN(TeacherTest)
#include "teacher_test.moc"
