// Teacher training on the tiny synthetic city, a few steps per epoch:
// checkpoints and curves are written, the loss is finite, and a run resumed
// after its first epoch ends with the same weights as an uninterrupted one.

#include <QTemporaryDir>
#include <QtTest>

#include <filesystem>

#include "core/io/structure_file.h"
#include "core/synth/synth_job.h"
#include "core/train/model_file.h"
#include "core/train/teacher.h"
#include "core/util/error.h"

using namespace stun;
namespace fs = std::filesystem;

class TeacherTest : public QObject {
  Q_OBJECT
  QTemporaryDir dir_;
  fs::path root_;

  TeacherTrainOptions options(const std::string& out, int epochs) {
    TeacherTrainOptions o;
    for (auto [d, split] : {std::pair{&o.train, "train"}, std::pair{&o.val, "val"}}) {
      *d = read_structure_file(root_ / "city/structure" /
                               (std::string("synthcity_") + split + ".mat"));
      d->db_root = (root_ / "city/database").string();
      d->q_root = (root_ / "city/queries").string();
    }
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
    synth::SynthOptions o;
    o.out = root_ / "city";
    o.preset = "tiny";
    o.db_per_split = 120;
    o.queries_per_split = 40;
    synth::run_synth(o);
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
