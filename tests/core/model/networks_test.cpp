// The networks: output shapes for every backbone, unit-norm mu, GeM against
// its formula, frozen BatchNorm affine parameters with mode-dependent running
// statistics, the STUN state names and the torchvision name map, and
// deterministic inference.

#include <QtTest>

#include <algorithm>
#include <cmath>
#include <set>

#include "core/model/backbone.h"
#include "core/model/stun_net.h"
#include "core/util/error.h"

using namespace stun;

Q_DECLARE_METATYPE(stun::BackboneArch)

namespace {

PlaceNet make_net(BackboneArch arch, bool student,
                  VarianceActivation act = VarianceActivation::kSigmoid) {
  PlaceNetOptions o;
  o.arch = arch;
  o.has_variance = student;
  o.variance_activation = act;
  return PlaceNet(o);
}

bool contains(const std::vector<std::string>& names, const std::string& key) {
  return std::find(names.begin(), names.end(), key) != names.end();
}

}  // namespace

class NetworksTest : public QObject {
  Q_OBJECT
 private slots:
  void initTestCase() { torch::manual_seed(7); }

  void outputShapes_data() {
    QTest::addColumn<BackboneArch>("arch");
    QTest::addColumn<int>("size");
    QTest::addColumn<int>("dim");
    QTest::newRow("resnet50 64px") << BackboneArch::kResNet50 << 64 << 2048;
    QTest::newRow("resnet18 64px") << BackboneArch::kResNet18 << 64 << 512;
    QTest::newRow("small 64px") << BackboneArch::kSmall << 64 << 256;
    QTest::newRow("small 80px") << BackboneArch::kSmall << 80 << 256;
    QTest::newRow("small 96px") << BackboneArch::kSmall << 96 << 256;
  }
  void outputShapes() {
    QFETCH(BackboneArch, arch);
    QFETCH(int, size);
    QFETCH(int, dim);
    QCOMPARE(embedding_dim(arch), int64_t(dim));
    const torch::Tensor x = torch::randn({2, 3, size, size - 16});  // not square, too
    for (bool student : {false, true}) {
      PlaceNet net = make_net(arch, student);
      net->eval();
      QCOMPARE(net->dim(), int64_t(dim));
      c10::InferenceMode guard;
      const PlaceOutput out = net->forward(x);
      QCOMPARE(out.mu.sizes().vec(), (std::vector<int64_t>{2, dim}));
      // mu is unit-norm per image.
      const torch::Tensor norms = out.mu.norm(2, 1);
      QVERIFY(torch::allclose(norms, torch::ones_like(norms), 1e-5, 1e-5));
      QCOMPARE(out.s.defined(), student);
      if (student) {
        QCOMPARE(out.s.sizes().vec(), (std::vector<int64_t>{2, dim}));
        // Sigmoid head: inside [0, 1] (an untrained ResNet-50 in eval mode has
        // large features, so float sigmoid can saturate to exactly 1).
        QVERIFY(out.s.min().item<float>() >= 0 && out.s.max().item<float>() <= 1);
      }
    }
  }

  void identityVarianceHeadIsUnconstrained() {
    PlaceNet net = make_net(BackboneArch::kSmall, true, VarianceActivation::kIdentity);
    net->eval();
    c10::InferenceMode guard;
    const torch::Tensor x = torch::randn({4, 3, 64, 64});
    const torch::Tensor f = net->features(x);
    const torch::Tensor expected = net->var_head[0]->as<torch::nn::Linear>()->forward(f);
    QVERIFY(torch::allclose(net->forward(x).s, expected));
  }

  void gemMatchesItsFormula() {
    // Channel 0: {1, 2, 3, 4}: mean of cubes (1 + 8 + 27 + 64) / 4 = 25 -> 25^(1/3).
    // Channel 1: {0, -1, 0.5, 2} clamps to {1e-6, 1e-6, 0.5, 2}:
    //   (2e-18 + 0.125 + 8) / 4 = 2.03125 -> 2.03125^(1/3).
    GeM gem;
    const torch::Tensor x =
        torch::tensor({1.f, 2.f, 3.f, 4.f, 0.f, -1.f, 0.5f, 2.f}).reshape({1, 2, 2, 2});
    const torch::Tensor y = gem(x);
    QCOMPARE(y.sizes().vec(), (std::vector<int64_t>{1, 2}));
    QVERIFY(std::abs(y[0][0].item<double>() - std::cbrt(25.0)) < 1e-5);
    QVERIFY(std::abs(y[0][1].item<double>() - std::cbrt(2.03125)) < 1e-5);

    // p is a learnable parameter named "p", initialised to 3, and gets a gradient.
    const auto params = gem->named_parameters();
    QCOMPARE(params.size(), size_t(1));
    QVERIFY(params.contains("p"));
    QCOMPARE(gem->p.item<double>(), 3.0);
    QVERIFY(gem->p.requires_grad());
    gem(x).sum().backward();
    QVERIFY(gem->p.grad().defined());
    QVERIFY(std::isfinite(gem->p.grad().item<double>()));
    QVERIFY(gem->p.grad().item<double>() != 0);

    // p = 1 is average pooling of the positive part.
    GeM mean_pool(1.0);
    QVERIFY(std::abs(mean_pool(x)[0][0].item<double>() - 2.5) < 1e-6);
  }

  void batchNormAffineIsFrozen() {
    PlaceNet net = make_net(BackboneArch::kResNet18, true);
    int bn = 0;
    for (const auto& m : net->modules(false)) {
      if (auto* b = m->as<stun::SyncedBatchNorm2d>()) {
        ++bn;
        QVERIFY(!b->weight.requires_grad());
        QVERIFY(!b->bias.requires_grad());
      }
    }
    QCOMPARE(bn, 20);  // resnet18: bn1 + 8 blocks x 2 + 3 downsample BNs
    for (const auto& kv : net->named_parameters()) {
      const bool is_bn = kv.key().find("bn") != std::string::npos ||
                         kv.key().find("backbone.1.") == 0 ||
                         kv.key().find("downsample.1.") != std::string::npos;
      QCOMPARE(kv.value().requires_grad(), !is_bn);
    }
    const auto trainable = trainable_parameters(*net);
    // 20 convs (17 + 3 downsample) + GeM p + var_head weight and bias.
    QCOMPARE(trainable.size(), size_t(20 + 1 + 2));

    PlaceNetOptions o;
    o.arch = BackboneArch::kSmall;
    o.freeze_bn_affine = false;
    PlaceNet free_net(o);
    QVERIFY(free_net->named_parameters()["backbone.1.weight"].requires_grad());
  }

  void runningStatsFollowTheMode() {
    PlaceNet net = make_net(BackboneArch::kSmall, false);
    const torch::Tensor mean0 = net->named_buffers()["backbone.1.running_mean"].clone();
    const torch::Tensor x = torch::randn({4, 3, 64, 64}) + 1.0;
    net->eval();
    {
      torch::NoGradGuard no_grad;
      net->forward(x);
    }
    QVERIFY(torch::equal(net->named_buffers()["backbone.1.running_mean"], mean0));
    net->train();
    net->forward(x);
    QVERIFY(!torch::equal(net->named_buffers()["backbone.1.running_mean"], mean0));
    QCOMPARE(net->named_buffers()["backbone.1.num_batches_tracked"].item<int64_t>(), int64_t(1));
  }

  void stateNamesAreStuns() {
    PlaceNet student = make_net(BackboneArch::kResNet50, true);
    const std::vector<std::string> names = state_names(*student);
    for (const char* key :
         {"backbone.0.weight", "backbone.1.weight", "backbone.1.bias", "backbone.1.running_mean",
          "backbone.1.running_var", "backbone.1.num_batches_tracked", "backbone.4.0.conv1.weight",
          "backbone.4.0.conv3.weight", "backbone.4.0.bn3.running_var",
          "backbone.4.0.downsample.0.weight", "backbone.4.0.downsample.1.running_mean",
          "backbone.5.3.conv2.weight", "backbone.6.5.bn2.bias", "backbone.7.2.conv3.weight",
          "backbone.8.p", "var_head.0.weight", "var_head.0.bias"})
      QVERIFY2(contains(names, key), key);
    QVERIFY(!contains(names, "backbone.4.1.downsample.0.weight"));  // only the first block
    // torchvision resnet50 has 320 state entries, 2 of them fc.*; plus GeM p
    // and the head's weight and bias.
    QCOMPARE(names.size(), size_t(318 + 1 + 2));
    QCOMPARE(student->named_parameters()["var_head.0.weight"].sizes().vec(),
             (std::vector<int64_t>{2048, 2048}));
    QCOMPARE(student->named_parameters()["backbone.4.0.conv1.weight"].sizes().vec(),
             (std::vector<int64_t>{64, 64, 1, 1}));

    PlaceNet teacher = make_net(BackboneArch::kResNet18, false);
    const std::vector<std::string> t = state_names(*teacher);
    QCOMPARE(t.size(), size_t(120 + 1));  // torchvision resnet18: 122 entries, 2 of them fc.*
    QVERIFY(!contains(t, "var_head.0.weight"));
    QVERIFY(contains(t, "backbone.5.0.downsample.0.weight"));
    QVERIFY(!contains(t, "backbone.4.0.downsample.0.weight"));  // 64 -> 64, stride 1
    QVERIFY(!contains(t, "backbone.4.0.conv3.weight"));         // BasicBlock
  }

  void torchvisionNameMap_data() {
    QTest::addColumn<QString>("torchvision");
    QTest::addColumn<QString>("ours");  // empty: no counterpart
    QTest::newRow("conv1") << "conv1.weight"
                           << "backbone.0.weight";
    QTest::newRow("bn1 stats") << "bn1.running_mean"
                               << "backbone.1.running_mean";
    QTest::newRow("bn1 count") << "bn1.num_batches_tracked"
                               << "backbone.1.num_batches_tracked";
    QTest::newRow("layer1") << "layer1.0.conv1.weight"
                            << "backbone.4.0.conv1.weight";
    QTest::newRow("layer2 downsample") << "layer2.0.downsample.0.weight"
                                       << "backbone.5.0.downsample.0.weight";
    QTest::newRow("layer3") << "layer3.5.bn3.bias"
                            << "backbone.6.5.bn3.bias";
    QTest::newRow("layer4") << "layer4.2.downsample.1.running_var"
                            << "backbone.7.2.downsample.1.running_var";
    QTest::newRow("fc weight dropped") << "fc.weight"
                                       << "";
    QTest::newRow("fc bias dropped") << "fc.bias"
                                     << "";
    QTest::newRow("unknown") << "layer5.0.conv1.weight"
                             << "";
    QTest::newRow("prefix only") << "conv1"
                                 << "";
    QTest::newRow("not a prefix match") << "conv10.weight"
                                        << "";
  }
  void torchvisionNameMap() {
    QFETCH(QString, torchvision);
    QFETCH(QString, ours);
    const auto mapped = stun_name_from_torchvision(torchvision.toStdString());
    QCOMPARE(mapped.has_value(), !ours.isEmpty());
    if (!mapped) return;
    QCOMPARE(QString::fromStdString(*mapped), ours);
    const auto back = torchvision_name_from_stun(*mapped);
    QVERIFY(back.has_value());
    QCOMPARE(QString::fromStdString(*back), torchvision);
  }

  void everyBackboneNameMapsBack() {
    // Every state entry of backbone.0-7 has a torchvision name, and the two
    // maps are inverse; GeM's p and the head have none.
    PlaceNet net = make_net(BackboneArch::kResNet50, true);
    std::set<std::string> torchvision_names;
    for (const std::string& name : state_names(*net)) {
      const auto tv = torchvision_name_from_stun(name);
      if (name == "backbone.8.p" || name.rfind("var_head.", 0) == 0) {
        QVERIFY2(!tv, name.c_str());
        continue;
      }
      QVERIFY2(tv.has_value(), name.c_str());
      QCOMPARE(stun_name_from_torchvision(*tv).value(), name);
      torchvision_names.insert(*tv);
    }
    QCOMPARE(torchvision_names.size(), size_t(318));
    QVERIFY(torchvision_names.count("layer3.5.conv3.weight"));
  }

  void inferenceIsDeterministic() {
    PlaceNet net = make_net(BackboneArch::kSmall, true);
    net->eval();
    const torch::Tensor x = torch::randn({3, 3, 64, 64});
    c10::InferenceMode guard;
    const PlaceOutput a = net->forward(x);
    const PlaceOutput b = net->forward(x);
    QVERIFY(torch::equal(a.mu, b.mu));
    QVERIFY(torch::equal(a.s, b.s));
    // One image alone gives the same as inside the batch (eval-mode BN).
    const PlaceOutput one = net->forward(x.slice(0, 1, 2));
    QVERIFY(torch::allclose(one.mu, a.mu.slice(0, 1, 2), 1e-5, 1e-6));
  }

  void backboneNames() {
    for (BackboneArch a : {BackboneArch::kResNet50, BackboneArch::kResNet18, BackboneArch::kSmall})
      QVERIFY(backbone_arch_from_string(to_string(a)) == a);
    QVERIFY_THROWS_EXCEPTION(StunError, backbone_arch_from_string("vgg16"));
  }

  void trainingStepReducesTheLoss() {
    // A few Adam steps on a fixed batch move mu towards a target: gradients
    // reach the trunk through GeM and the frozen-affine BatchNorms.
    PlaceNet net = make_net(BackboneArch::kSmall, false);
    net->train();
    const torch::Tensor x = torch::randn({4, 3, 64, 64});
    const torch::Tensor target = torch::nn::functional::normalize(
        torch::randn({4, 256}), torch::nn::functional::NormalizeFuncOptions().dim(1));
    torch::optim::Adam opt(trainable_parameters(*net), torch::optim::AdamOptions(1e-2));
    double first = 0, last = 0;
    for (int step = 0; step < 5; ++step) {
      opt.zero_grad();
      const torch::Tensor loss = (net->forward(x).mu - target).pow(2).sum(1).mean();
      loss.backward();
      opt.step();
      (step == 0 ? first : last) = loss.item<double>();
    }
    QVERIFY2(last < first, qPrintable(QString("%1 -> %2").arg(first).arg(last)));
    QCOMPARE(net->named_parameters()["backbone.1.weight"].min().item<double>(), 1.0);
  }
};

QTEST_APPLESS_MAIN(NetworksTest)
#include "networks_test.moc"
