// network_cost(): the multiply-adds of every convolution and linear layer,
// against counts taken independently (forward hooks on torchvision's
// resnet50 / resnet18 and on bench/train_reference.py's small trunk, summing
// each convolution's output elements x in_channels/groups x kernel area for
// one image), and the backward pass's terms as requires_grad stands.

#include <QtTest>

#include "core/model/flops.h"
#include "core/util/error.h"

using namespace stun;

namespace {

PlaceNet make_net(BackboneArch arch, bool student) {
  PlaceNetOptions o;
  o.arch = arch;
  o.has_variance = student;
  return PlaceNet(o);
}

}  // namespace

class FlopsTest : public QObject {
  Q_OBJECT
 private slots:
  void forward_matches_independent_counts() {
    struct Case {
      BackboneArch arch;
      int64_t size;
      double macs;  // counted with PyTorch forward hooks, see the file's comment
    };
    const Case cases[] = {{BackboneArch::kResNet50, 224, 4087136256.0},
                          {BackboneArch::kResNet50, 200, 3496774656.0},
                          {BackboneArch::kResNet18, 224, 1813561344.0},
                          {BackboneArch::kSmall, 64, 29196288.0},
                          {BackboneArch::kSmall, 80, 45619200.0}};
    for (const Case& c : cases) {
      const NetworkCost cost = network_cost(make_net(c.arch, false), c.size, c.size);
      QCOMPARE(cost.forward, 2 * c.macs);
    }
  }

  void non_square_images_follow_each_extent() {
    const PlaceNet net = make_net(BackboneArch::kSmall, false);
    const NetworkCost wide = network_cost(net, 64, 128);
    const NetworkCost square = network_cost(net, 64, 64);
    QVERIFY(wide.forward > 1.9 * square.forward && wide.forward < 2.1 * square.forward);
    QCOMPARE(wide.layers.front().output, (std::vector<int64_t>{32, 32, 64}));
  }

  void teacher_backward_skips_only_the_stems_input_gradient() {
    // BatchNorm's affine parameters are frozen (the default); every
    // convolution is trained, so each one but the stem also passes its
    // gradient down.
    const NetworkCost cost = network_cost(make_net(BackboneArch::kResNet50, false), 200, 200);
    const LayerCost& stem = cost.layers.front();
    QCOMPARE(QString::fromStdString(stem.name), QString("backbone.0"));
    QCOMPARE(stem.input_grad, 0.0);
    QCOMPARE(stem.weight_grad, stem.forward);
    QCOMPARE(stem.forward, 2.0 * 64 * 3 * 7 * 7 * 100 * 100);
    for (size_t i = 1; i < cost.layers.size(); ++i) {
      QCOMPARE(cost.layers[i].input_grad, cost.layers[i].forward);
      QCOMPARE(cost.layers[i].weight_grad, cost.layers[i].forward);
    }
    QCOMPARE(cost.backward, 2 * cost.forward - stem.forward);
    QCOMPARE(cost.layers.size(), size_t(53));  // ResNet-50: 49 + 4 downsample convolutions
    QCOMPARE(cost.layers.back().output, (std::vector<int64_t>{2048, 7, 7}));
  }

  void student_adds_the_variance_head() {
    const NetworkCost teacher = network_cost(make_net(BackboneArch::kSmall, false), 64, 64);
    const NetworkCost student = network_cost(make_net(BackboneArch::kSmall, true), 64, 64);
    const double head = 2.0 * 256 * 256;
    QCOMPARE(student.forward, teacher.forward + head);
    QCOMPARE(QString::fromStdString(student.layers.back().name), QString("var_head.0"));
    QCOMPARE(student.backward, teacher.backward + 2 * head);  // weight and input gradients
  }

  void a_frozen_backbone_costs_only_the_heads_weight_gradient() {
    // PFE's training: the backbone is frozen and only the head learns.
    PlaceNet net = make_net(BackboneArch::kResNet50, true);
    for (auto& p : net->backbone->parameters()) p.set_requires_grad(false);
    const NetworkCost cost = network_cost(net, 200, 200);
    QCOMPARE(cost.backward, 2.0 * 2048 * 2048);
  }

  void a_frozen_stem_stops_nothing_below_a_trained_layer() {
    // Freezing the stem removes its weight gradient; the layers after it
    // still compute their input gradients down to the first trained layer.
    PlaceNet net = make_net(BackboneArch::kSmall, false);
    net->backbone[0]->as<torch::nn::Conv2d>()->weight.set_requires_grad(false);
    const NetworkCost cost = network_cost(net, 64, 64);
    const LayerCost& stem = cost.layers.front();
    QCOMPARE(stem.weight_grad, 0.0);
    QCOMPARE(cost.layers[1].input_grad, 0.0);  // nothing before layer1's first conv is trained
    QCOMPARE(cost.layers[2].input_grad, cost.layers[2].forward);
  }
};

QTEST_APPLESS_MAIN(FlopsTest)
#include "flops_test.moc"
