// FoldedNet: BatchNorm folded into the convolutions and run on oneDNN gives
// PlaceNet's eval-mode outputs to float32 rounding, for every backbone and
// both heads, with random BatchNorm statistics and affine parameters (so a
// wrong fold shows); it reads the running statistics whatever the net's
// mode, refuses MC Dropout nets, and its convolutions and BatchNorms are a
// snapshot of the weights.

#include <QtTest>

#include "core/model/folded_net.h"
#include "core/util/error.h"

using namespace stun;

namespace {

PlaceNet random_net(BackboneArch arch, bool student) {
  PlaceNetOptions o;
  o.arch = arch;
  o.has_variance = student;
  PlaceNet net(o);
  torch::NoGradGuard no_grad;
  for (auto& m : net->modules(false)) {
    if (auto* b = m->as<SyncedBatchNorm2d>()) {
      b->running_mean.uniform_(-0.2, 0.2);
      b->running_var.uniform_(0.5, 1.5);
      b->weight.uniform_(0.5, 1.5);
      b->bias.uniform_(-0.2, 0.2);
    }
  }
  net->eval();
  return net;
}

double relative_error(const torch::Tensor& a, const torch::Tensor& b) {
  return ((a - b).abs().max() / b.abs().max()).item<double>();
}

}  // namespace

class FoldedNetTest : public QObject {
  Q_OBJECT
 private slots:
  void initTestCase() {
    torch::manual_seed(11);
    if (!FoldedNet::supported(random_net(BackboneArch::kSmall, false)))
      QSKIP("this LibTorch has no oneDNN");
  }

  void matches_eval_forward_data() {
    QTest::addColumn<int>("arch");
    QTest::addColumn<bool>("student");
    QTest::addColumn<int>("size");
    QTest::newRow("small teacher 64") << int(BackboneArch::kSmall) << false << 64;
    QTest::newRow("small student 80") << int(BackboneArch::kSmall) << true << 80;
    QTest::newRow("resnet18 student 96") << int(BackboneArch::kResNet18) << true << 96;
    QTest::newRow("resnet50 student 112") << int(BackboneArch::kResNet50) << true << 112;
  }
  void matches_eval_forward() {
    QFETCH(int, arch);
    QFETCH(bool, student);
    QFETCH(int, size);
    PlaceNet net = random_net(BackboneArch(arch), student);
    const torch::Tensor x = torch::randn({3, 3, size, size});
    PlaceOutput want;
    {
      torch::NoGradGuard no_grad;
      want = net->forward(x);
    }
    FoldedNet folded(net);
    const PlaceOutput got = folded.forward(x);
    QCOMPARE(got.mu.sizes().vec(), want.mu.sizes().vec());
    QVERIFY2(relative_error(got.mu, want.mu) < 1e-5,
             qPrintable(QString::number(relative_error(got.mu, want.mu))));
    QCOMPARE(got.s.defined(), student);
    // The head's 2048-term dot products of random weights cancel, which
    // magnifies the features' float32 rounding about tenfold in s.
    if (student)
      QVERIFY2(relative_error(got.s, want.s) < 2e-4,
               qPrintable(QString::number(relative_error(got.s, want.s))));
    QVERIFY(!got.mu.is_mkldnn());
  }

  void uses_running_statistics_in_any_mode() {
    PlaceNet net = random_net(BackboneArch::kSmall, false);
    const torch::Tensor x = torch::randn({4, 3, 64, 64});
    torch::Tensor want;
    {
      torch::NoGradGuard no_grad;
      want = net->forward(x).mu;
    }
    net->train();
    FoldedNet folded(net);
    QVERIFY(relative_error(folded.forward(x).mu, want) < 1e-5);
  }

  void is_a_snapshot_of_the_weights() {
    PlaceNet net = random_net(BackboneArch::kSmall, false);
    const torch::Tensor x = torch::randn({2, 3, 64, 64});
    FoldedNet folded(net);
    const torch::Tensor before = folded.forward(x).mu;
    {
      torch::NoGradGuard no_grad;
      for (auto& p : net->parameters())
        if (p.dim() == 4) p.mul_(1.5);
      for (auto& b : net->buffers())
        if (b.dim() == 1 && b.is_floating_point()) b.mul_(1.5);
    }
    QVERIFY(torch::equal(folded.forward(x).mu, before));
  }

  void refuses_mc_dropout() {
    PlaceNetOptions o;
    o.arch = BackboneArch::kSmall;
    o.dropout_p = 0.1;
    PlaceNet net(o);
    QVERIFY(!FoldedNet::supported(net));
    QVERIFY_THROWS_EXCEPTION(StunError, FoldedNet{net});
  }
};

QTEST_APPLESS_MAIN(FoldedNetTest)
#include "folded_net_test.moc"
