// Models in use: checkpoints round-trip with their sidecar, a file's
// architecture is recognised (and a wrong one named), embedding a dataset
// gives unit descriptors and positive variances, and `stun embed` writes a
// run file that `stun eval` reads.

#include <QProcess>
#include <QTemporaryDir>
#include <QtTest>

#include <filesystem>

#include "core/io/run_file.h"
#include "core/io/structure_file.h"
#include "core/train/embed.h"
#include "core/train/model_file.h"
#include "core/util/error.h"
#include "tests/support/tiny_city.h"

using namespace stun;
namespace fs = std::filesystem;

class EmbedTest : public QObject {
  Q_OBJECT
  QTemporaryDir dir_;
  fs::path root_;

  PlaceNet small_net(bool variance) {
    torch::manual_seed(5);
    PlaceNetOptions o;
    o.arch = BackboneArch::kSmall;
    o.has_variance = variance;
    return PlaceNet(o);
  }

 private Q_SLOTS:
  void initTestCase() {
    root_ = dir_.path().toStdString();
    testing::make_tiny_city(root_ / "city", 40, 20, 1);
  }

  void checkpointRoundTrip() {
    PlaceNet net = small_net(true);
    ModelInfo info;
    info.net = net->options();
    info.input_size = 64;
    info.kind = "stun";
    info.loss = "triplet";
    const fs::path file = root_ / "student.pt";
    save_model(net, info, file, {{"epoch", 3}});
    QVERIFY(fs::exists(sidecar_path(file)));
    LoadedModel back = load_model(file);
    QCOMPARE(back.info.input_size, 64);
    QCOMPARE(back.info.kind, std::string("stun"));
    QCOMPARE(back.info.loss, std::string("triplet"));
    QVERIFY(back.info.net.has_variance);
    QCOMPARE(back.info.sidecar["epoch"].get<int>(), 3);
    net->eval();
    back.net->eval();
    c10::InferenceMode guard;
    const torch::Tensor x = torch::randn({2, 3, 64, 64});
    const PlaceOutput a = net->forward(x), b = back.net->forward(x);
    QVERIFY(torch::equal(a.mu, b.mu));
    QVERIFY(torch::equal(a.s, b.s));
    // Frozen BatchNorm affine parameters stay frozen after loading.
    for (const auto& p : back.net->named_parameters()) {
      if (p.key().find(".bn") != std::string::npos || p.key() == "backbone.1.weight") {
        QVERIFY2(!p.value().requires_grad(), p.key().c_str());
      }
    }
  }

  void wrongArchitectureNamesTheKey() {
    PlaceNet net = small_net(false);
    PlaceNetOptions o;
    o.arch = BackboneArch::kResNet18;
    PlaceNet other(o);
    std::vector<std::pair<std::string, torch::Tensor>> state;
    for (const auto& p : other->named_parameters()) state.emplace_back(p.key(), p.value());
    for (const auto& b : other->named_buffers()) state.emplace_back(b.key(), b.value());
    try {
      assign_state(net, state, "r18.pth");
      QFAIL("a resnet18 state was accepted by the small net");
    } catch (const StunError& e) {
      const QString m = e.what();
      QVERIFY2(m.startsWith("r18.pth: key 'backbone."), qPrintable(m));
      QVERIFY2(m.contains("has shape [") && m.contains("expected ["), qPrintable(m));
    }
    QVERIFY_THROWS_EXCEPTION(StunError, load_model(root_ / "absent.pt"));
  }

  void embedsADataset() {
    PlaceNet net = small_net(true);
    PlaceDataset d = testing::tiny_city_split(root_ / "city", "test");
    EmbedOptions eo;
    eo.input_size = 64;
    eo.batch = 7;  // not a divisor: the last batch is short
    const MethodDescriptors m = embed_dataset(net, "stun", "stun", d, eo);
    QCOMPARE(m.db_mu.rows, d.num_db());
    QCOMPARE(m.q_mu.rows, d.num_queries());
    QCOMPARE(m.q_mu.cols, net->dim());
    QCOMPARE(m.q_sigma_sq.cols, net->dim());
    for (int64_t i = 0; i < m.q_mu.rows; ++i) {
      double s = 0;
      for (int64_t j = 0; j < m.q_mu.cols; ++j) s += double(m.q_mu(i, j)) * m.q_mu(i, j);
      QVERIFY(std::fabs(s - 1.0) < 1e-4);
    }
    for (float v : m.q_sigma_sq.data) QVERIFY(v > 0.0f && std::isfinite(v));
    // Batch size does not change the result.
    eo.batch = 32;
    const MethodDescriptors m2 = embed_dataset(net, "stun", "stun", d, eo);
    for (size_t i = 0; i < m.q_mu.data.size(); ++i)
      QVERIFY(std::fabs(m.q_mu.data[i] - m2.q_mu.data[i]) < 1e-5);
  }

  void missingImageIsNamed() {
    PlaceNet net = small_net(false);
    EmbedOptions eo;
    eo.input_size = 64;
    try {
      embed_images(net, root_ / "city/database", {"test/000000_yaw01.jpg", "test/nope.jpg"}, eo,
                   "db");
      QFAIL("missing image accepted");
    } catch (const StunError& e) {
      QVERIFY2(QString(e.what()).contains("nope.jpg"), e.what());
    }
  }

  // The command as a user runs it.
  void embedCommandWritesARunFile() {
    PlaceNet teacher = small_net(false);
    ModelInfo info;
    info.net = teacher->options();
    info.input_size = 64;
    save_model(teacher, info, root_ / "teacher.pt");
    PlaceNet student = small_net(true);
    info.net = student->options();
    info.kind = "stun";
    save_model(student, info, root_ / "stun.pt");
    const QString out = QString::fromStdString((root_ / "run.h5").string());
    QProcess p;
    p.start(qEnvironmentVariable("STUN_BINARY"),
            {"embed", "--data",
             QString::fromStdString((root_ / "city/structure/synthcity_test.mat").string()),
             "--model", QString::fromStdString("teacher=" + (root_ / "teacher.pt").string()),
             "--model", QString::fromStdString("stun=" + (root_ / "stun.pt").string()), "--out",
             out, "--threads", "2"});
    QVERIFY(p.waitForFinished(120000));
    QVERIFY2(p.exitCode() == 0, p.readAllStandardError().constData());
    const QString printed = p.readAllStandardOutput();
    QVERIFY(printed.contains("r@1/5/10"));
    const RunFile run = read_run_file(out.toStdString());
    QCOMPARE(run.methods.size(), size_t(2));
    QCOMPARE(run.methods[0].name, std::string("teacher"));
    QCOMPARE(run.methods[0].kind, std::string("teacher"));
    QCOMPARE(run.methods[0].sigma_dim, int64_t(0));
    QCOMPARE(run.methods[1].kind, std::string("stun"));
    QCOMPARE(run.methods[1].sigma_dim, run.methods[1].dim);
    QCOMPARE(run.methods[1].backbone, std::string("small"));
    QCOMPARE(run.methods[1].input_size, int64_t(64));
    QCOMPARE(run.radius_m, 10.0);
    // A bad model spec is a clear error.
    p.start(qEnvironmentVariable("STUN_BINARY"),
            {"embed", "--data",
             QString::fromStdString((root_ / "city/structure/synthcity_test.mat").string()),
             "--model", "broken", "--out", out + ".x"});
    QVERIFY(p.waitForFinished(60000));
    QVERIFY(p.exitCode() != 0);
    QVERIFY(QString(p.readAllStandardError()).contains("NAME=CKPT"));
    QVERIFY(!QFile::exists(out + ".x"));
  }
};

QTEST_GUILESS_MAIN(EmbedTest)
#include "embed_test.moc"
