// The baselines train on the tiny synthetic city for a few steps; their
// network and loss lower the loss of a fixed batch in a few more steps (MC
// Dropout, BTL), PFE lowers its loss per epoch on cached features; their
// checkpoints are recognised by load_model, and embed_run gives each its
// kind: MC Dropout with several passes (Ds = D), BTL with Ds = 1, PFE by L2
// and ranked by MLS.

#include <QTemporaryDir>
#include <QtTest>

#include <filesystem>

#include "core/eval/mls.h"
#include "core/io/structure_file.h"
#include "core/model/baseline_losses.h"
#include "core/model/losses.h"
#include "core/train/embed.h"
#include "core/train/model_file.h"
#include "core/train/pfe.h"
#include "core/train/teacher.h"
#include "core/train/training_run.h"
#include "core/util/error.h"
#include "tests/support/tiny_city.h"

using namespace stun;
namespace fs = std::filesystem;

class BaselinesTest : public QObject {
  Q_OBJECT
  QTemporaryDir dir_;
  fs::path root_;
  PlaceDataset train_, val_, test_;

  TeacherTrainOptions teacher_options(const std::string& out, const std::string& method) {
    TeacherTrainOptions o;
    o.train = train_;
    o.val = val_;
    o.preset = preset_by_name("tiny");
    o.preset.epochs = 3;
    o.preset.early_stopping_patience = 10;
    o.method = method;
    o.out_dir = root_ / out;
    o.seed = 3;
    o.max_steps_per_epoch = 4;
    return o;
  }

  // A fixed batch of 8 training tuples: the query, its nearest database
  // image, 4 database images beyond posDistThr.
  void fixed_batch(torch::Tensor& q, torch::Tensor& p, torch::Tensor& n) {
    std::vector<std::string> qn, pn, nn;
    for (int64_t i = 0; i < 8; ++i) {
      int64_t best = 0;
      double bd = 1e300;
      std::vector<int64_t> far;
      for (int64_t j = 0; j < train_.num_db(); ++j) {
        const double dx = train_.utm_db(j, 0) - train_.utm_q(i * 3, 0);
        const double dy = train_.utm_db(j, 1) - train_.utm_q(i * 3, 1);
        const double d2 = dx * dx + dy * dy;
        if (d2 < bd) bd = d2, best = j;
        if (d2 > 625 && far.size() < 4 && j % 7 == i % 7) far.push_back(j);
      }
      QCOMPARE(far.size(), size_t(4));
      qn.push_back(train_.q_images[size_t(i * 3)]);
      pn.push_back(train_.db_images[size_t(best)]);
      for (int64_t f : far) nn.push_back(train_.db_images[size_t(f)]);
    }
    EmbedOptions eo;
    eo.input_size = 64;
    q = load_image_batch(train_.q_root, qn, eo);
    p = load_image_batch(train_.db_root, pn, eo);
    n = load_image_batch(train_.db_root, nn, eo);
  }

  // The method's own loss on a batch (train mode, as training sees it).
  static torch::Tensor loss_of(PlaceNet& net, bool btl, const torch::Tensor& q,
                               const torch::Tensor& p, const torch::Tensor& n) {
    const auto oq = net->forward(q), op = net->forward(p), on = net->forward(n);
    const auto negs = on.mu.view({8, 4, -1});
    return btl ? bayesian_triplet_loss(oq.mu, oq.s, op.mu, op.s, negs, on.s.view({8, 4, 1}))
               : triplet_loss(oq.mu, op.mu, negs);
  }

  // The loss on a fixed batch (MC Dropout: averaged over 8 seeded passes).
  double batch_loss(PlaceNet& net, bool btl, const torch::Tensor& q, const torch::Tensor& p,
                    const torch::Tensor& n) {
    net->train();
    torch::NoGradGuard ng;
    double sum = 0;
    const int passes = net->options().dropout_p > 0 ? 8 : 1;
    for (int i = 0; i < passes; ++i) {
      torch::manual_seed(uint64_t(100 + i));
      sum += loss_of(net, btl, q, p, n).item<double>();
    }
    return sum / passes;
  }

  // Ten Adam steps of the trained checkpoint's network and loss on a fixed
  // batch lower that batch's loss (the gradients reach every part that trains).
  void steps_lower_the_loss(const fs::path& ckpt, bool btl) {
    LoadedModel m = load_model(ckpt);
    torch::Tensor q, p, n;
    fixed_batch(q, p, n);
    const double before = batch_loss(m.net, btl, q, p, n);
    torch::optim::Adam opt(trainable_parameters(*m.net), torch::optim::AdamOptions(1e-3));
    for (int i = 0; i < 10; ++i) {
      m.net->train();
      opt.zero_grad();
      loss_of(m.net, btl, q, p, n).backward();
      opt.step();
    }
    const double after = batch_loss(m.net, btl, q, p, n);
    qInfo("%s loss on a fixed batch: %.4f -> %.4f after 10 steps", m.info.kind.c_str(), before,
          after);
    QVERIFY(std::isfinite(before) && std::isfinite(after));
    QVERIFY(after < before);
  }

 private Q_SLOTS:
  void initTestCase() {
    root_ = dir_.path().toStdString();
    testing::make_tiny_city(root_ / "city", 120, 40, 1);
    train_ = testing::tiny_city_split(root_ / "city", "train");
    val_ = testing::tiny_city_split(root_ / "city", "val");
    test_ = testing::tiny_city_split(root_ / "city", "test");
  }

  void mcDropoutTrainsAndLowersItsLoss() {
    const TeacherTrainResult r = train_teacher(teacher_options("mc", "mc_dropout"));
    QCOMPARE(r.epochs.size(), size_t(3));
    LoadedModel m = load_model(r.last_checkpoint);
    QCOMPARE(m.info.kind, std::string("mc_dropout"));
    QCOMPARE(m.info.net.dropout_p, 0.2);
    QCOMPARE(m.info.sigma_dim, int64_t(0));
    for (const auto& e : r.epochs) QVERIFY(std::isfinite(e.loss) && e.tuples > 0);
    steps_lower_the_loss(r.last_checkpoint, false);
  }

  void btlTrainsAndLowersItsLoss() {
    const TeacherTrainResult r = train_teacher(teacher_options("btl", "btl"));
    for (const auto& e : r.epochs) QVERIFY(std::isfinite(e.loss));
    LoadedModel m = load_model(r.last_checkpoint);
    QCOMPARE(m.info.kind, std::string("btl"));
    QCOMPARE(m.info.loss, std::string("btl"));
    QCOMPARE(m.info.sigma_dim, int64_t(1));
    steps_lower_the_loss(r.last_checkpoint, true);
  }

  void pfeTrainsOnAFrozenTeacher() {
    const TeacherTrainResult t = train_teacher(teacher_options("teacher", "teacher"));
    PfeTrainOptions o;
    o.train = train_;
    o.val = val_;
    o.teacher = t.best_checkpoint;
    o.preset = preset_by_name("tiny");
    o.preset.student_epochs = 3;
    o.out_dir = root_ / "pfe";
    const PfeTrainResult r = train_pfe(o);
    QCOMPARE(r.epochs.size(), size_t(3));
    qInfo("PFE -MLS per pair: epoch 1 %.3f (val %.3f) -> epoch 3 %.3f (val %.3f)",
          r.epochs.front().loss, r.epochs.front().val_loss, r.epochs.back().loss,
          r.epochs.back().val_loss);
    QVERIFY(r.epochs.back().loss < r.epochs.front().loss);
    QVERIFY(r.epochs.back().val_loss < r.epochs.front().val_loss);
    LoadedModel pfe = load_model(r.best_checkpoint), teacher = load_model(t.best_checkpoint);
    QCOMPARE(pfe.info.kind, std::string("pfe"));
    QCOMPARE(pfe.info.sigma_dim, pfe.info.dim);
    // The backbone is the teacher's, untouched.
    for (const auto& p : teacher.net->named_parameters()) {
      QVERIFY(torch::equal(p.value(), pfe.net->named_parameters()[p.key()]));
    }
  }

  // Stopping after one epoch and resuming gives the uninterrupted run's
  // epochs and weights (the optimizer state and learning rate come back from
  // last.pt). Needs pfeTrainsOnAFrozenTeacher's teacher and 3-epoch run.
  void pfeResumesToTheUninterruptedRun() {
    PfeTrainOptions o;
    o.train = train_;
    o.val = val_;
    o.teacher = root_ / "teacher/best.pt";
    o.preset = preset_by_name("tiny");
    o.preset.student_epochs = 1;
    o.out_dir = root_ / "pfe_resumed";
    QCOMPARE(train_pfe(o).epochs.size(), size_t(1));
    o.preset.student_epochs = 3;
    o.resume = true;
    const PfeTrainResult resumed = train_pfe(o);
    QCOMPARE(resumed.epochs.size(), size_t(3));
    LoadedModel a = load_model(root_ / "pfe/last.pt"), b = load_model(resumed.last_checkpoint);
    const EpochCurves full = EpochCurves::from_json(a.info.sidecar.at("curves"), "pfe/last.pt");
    QCOMPARE(full.size(), size_t(3));
    for (size_t e = 0; e < 3; ++e) {
      QCOMPARE(resumed.epochs[e].loss, full.at("loss", e));
      QCOMPARE(resumed.epochs[e].val_loss, full.at("val_loss", e));
    }
    for (const auto& p : a.net->named_parameters()) {
      QVERIFY2(torch::equal(p.value(), b.net->named_parameters()[p.key()]), p.key().c_str());
    }
  }

  // BTL from a trained teacher starts as the released BTL baseline does:
  // the teacher's weights, and a variance head with zero weights and
  // v = 1e-3 for every image (PyTorch's default start put v near 0.69, 180x
  // the prior, and lost most of the teacher's recall). At a vanishing
  // learning rate the start is what the embedding shows.
  void btlStartsFromItsTeacherAtTheReleasedVariance() {
    TeacherTrainOptions o = teacher_options("btl_start", "btl");
    o.pretrained = root_ / "teacher/best.pt";
    o.preset.learning_rate = 1e-12;
    o.preset.epochs = 1;
    o.max_steps_per_epoch = 1;
    const TeacherTrainResult r = train_teacher(o);
    const LoadedModel m = load_model(r.best_checkpoint);
    QCOMPARE(m.info.sidecar.at("variance_init").get<std::string>(), std::string(kBtlVarianceInit));
    const RunFile run = embed_run(
        test_, {{"teacher", root_ / "teacher/best.pt", false}, {"btl", r.best_checkpoint, false}},
        EmbedRunOptions());
    const MethodRecord* btl = run.find_method("btl");
    const MethodRecord* teacher = run.find_method("teacher");
    for (float v : btl->q_sigma_sq.data)
      QVERIFY2(std::abs(v - 1.001e-3) < 1e-6, qPrintable(QString::number(v)));
    for (float v : btl->db_sigma_sq.data) QVERIFY(std::abs(v - 1.001e-3) < 1e-6);
    // The means are the teacher's (up to one step's batch-norm statistics).
    double cosine = 0;
    const int64_t d = teacher->q_mu.cols;
    for (int64_t i = 0; i < teacher->q_mu.rows; ++i) {
      double dot = 0;
      for (int64_t j = 0; j < d; ++j)
        dot += double(teacher->q_mu.data[size_t(i * d + j)]) * btl->q_mu.data[size_t(i * d + j)];
      cosine += dot / double(teacher->q_mu.rows);
    }
    QVERIFY2(cosine > 0.99, qPrintable(QString::number(cosine)));
  }

  void embedRunGivesEachBaselineItsKind() {
    EmbedRunOptions eo;
    eo.mc_passes = 5;
    const RunFile run = embed_run(test_,
                                  {{"mc", root_ / "mc/best.pt", false},
                                   {"btl", root_ / "btl/best.pt", false},
                                   {"pfe", root_ / "pfe/best.pt", false},
                                   {"pfe_mls", root_ / "pfe/best.pt", true}},
                                  eo);
    const MethodRecord* mc = run.find_method("mc");
    QCOMPARE(mc->kind, std::string("mc_dropout"));
    QCOMPARE(mc->q_sigma_sq.cols, mc->q_mu.cols);
    double var_sum = 0;
    for (float v : mc->q_sigma_sq.data) var_sum += v;
    QVERIFY(var_sum > 0);
    QCOMPARE(run.find_method("btl")->kind, std::string("btl"));
    QCOMPARE(run.find_method("btl")->q_sigma_sq.cols, int64_t(1));
    const MethodRecord* pfe = run.find_method("pfe");
    const MethodRecord* mls = run.find_method("pfe_mls");
    QCOMPARE(pfe->kind, std::string("pfe"));
    QCOMPARE(mls->kind, std::string("pfe_mls"));
    QCOMPARE(mls->q_mu.data, pfe->q_mu.data);  // embedded once
    MlsOptions mo;
    const Retrieval expected =
        mls_search(mls->db_mu, mls->db_sigma_sq, mls->q_mu, mls->q_sigma_sq, mo);
    QCOMPARE(mls->retrieval.preds.data, expected.preds.data);
    QCOMPARE(mls->retrieval.dists.data, expected.dists.data);
    // MLS on something without a per-dimension variance is an error naming the file.
    try {
      embed_run(test_, {{"x", root_ / "btl/best.pt", true}}, eo);
      QFAIL("expected an error");
    } catch (const StunError& e) {
      QVERIFY(std::string(e.what()).find("btl/best.pt") != std::string::npos);
    }
  }
};

QTEST_GUILESS_MAIN(BaselinesTest)
#include "baselines_test.moc"
