// The baselines' pieces in the model layer: the Bayesian triplet loss
// against a hand-computed case (its moments confirmed by a Monte Carlo run
// of 400,000 samples: E = -2.0026, Var = 1.8422) and a finite-difference
// check of its gradient; PFE's MLS score against the formula written out;
// MC Dropout (different passes, variance growing with p, unchanged state
// names) and the 1-D variance head of BTL.

#include <QtTest>

#include <cmath>

#include "core/model/backbone.h"
#include "core/model/baseline_losses.h"
#include "core/model/stun_net.h"

using namespace stun;

namespace {

torch::Tensor t2(std::initializer_list<double> v) {
  return torch::tensor(std::vector<double>(v), torch::kFloat64).view({1, -1});
}

PlaceNet small_net(double p, bool btl = false) {
  PlaceNetOptions o;
  o.arch = BackboneArch::kSmall;
  o.dropout_p = p;
  if (btl) {
    o.has_variance = true;
    o.variance_dim = 1;
    o.variance_activation = VarianceActivation::kSoftplus;
  }
  torch::manual_seed(5);
  return PlaceNet(o);
}

}  // namespace

class BaselinesModelTest : public QObject {
  Q_OBJECT

 private Q_SLOTS:
  void btlMomentsAndLossByHand() {
    // a = (1, 0), p = (1, 0), n = (0, 1), every variance 0.1 (isotropic).
    // E[tau] = sum_d mu_p^2 + v - mu_n^2 - v - 2 mu_a (mu_p - mu_n) = -1 - 1 = -2.
    // T1 = (0.23, 0.03), T2 = (0.23, 0.43), T3 = 0: Var = 2 (0.26) + 2 (0.66) = 1.84.
    const auto v = torch::full({1, 1}, 0.1, torch::kFloat64);
    const auto [mean, var] = btl_tau_moments(t2({1, 0}), v, t2({1, 0}), v, t2({0, 1}), v);
    QVERIFY(std::fabs(mean.item<double>() + 2.0) < 1e-12);
    QVERIFY(std::fabs(var.item<double>() - 1.84) < 1e-12);
    // -log Phi((0 - (-2)) / sqrt(1.84)) = 0.0727689...; KL of each image to
    // N(0, I/2): 0.5 (2 * 0.1 / 0.5 + 1 / 0.5 - 2 + 2 log 5) = 1.80944, three images.
    BtlOptions o;
    o.kl_weight = 0;
    const auto neg = t2({0, 1}).view({1, 1, 2});
    const auto vn = v.view({1, 1, 1});
    const double nll =
        bayesian_triplet_loss(t2({1, 0}), v, t2({1, 0}), v, neg, vn, {}, o).item<double>();
    QVERIFY2(std::fabs(nll - 0.07276890644111966) < 1e-7,
             qPrintable(QString::number(nll, 'g', 12)));
    o.kl_weight = 1.0;
    const double with_kl =
        bayesian_triplet_loss(t2({1, 0}), v, t2({1, 0}), v, neg, vn, {}, o).item<double>();
    QVERIFY(std::fabs(with_kl - nll - 5.4283137373023) < 1e-9);
    // Default weight 1e-6.
    const double dflt = bayesian_triplet_loss(t2({1, 0}), v, t2({1, 0}), v, neg, vn).item<double>();
    QVERIFY(std::fabs(dflt - nll - 5.4283137373023e-6) < 1e-12);
  }

  void btlMaskIgnoresPaddedNegatives() {
    torch::manual_seed(1);
    const auto a = torch::randn({2, 4}, torch::kFloat64), p = torch::randn({2, 4}, torch::kFloat64);
    const auto n = torch::randn({2, 3, 4}, torch::kFloat64);
    const auto va = torch::rand({2, 1}, torch::kFloat64) + 0.1;
    const auto vp = torch::rand({2, 1}, torch::kFloat64) + 0.1;
    const auto vn = torch::rand({2, 3, 1}, torch::kFloat64) + 0.1;
    auto mask = torch::ones({2, 3}, torch::kBool);
    mask[1][2] = false;
    BtlOptions o;
    o.kl_weight = 0;
    const double masked = bayesian_triplet_loss(a, va, p, vp, n, vn, mask, o).item<double>();
    // The same from the five real triplets one at a time.
    double sum = 0;
    for (int b = 0; b < 2; ++b)
      for (int j = 0; j < (b == 1 ? 2 : 3); ++j)
        sum += bayesian_triplet_loss(a[b].view({1, 4}), va[b].view({1, 1}), p[b].view({1, 4}),
                                     vp[b].view({1, 1}), n[b][j].view({1, 1, 4}),
                                     vn[b][j].view({1, 1, 1}), {}, o)
                   .item<double>();
    QVERIFY(std::fabs(masked - sum / 5) < 1e-12);
  }

  void btlGradientMatchesFiniteDifferences() {
    torch::manual_seed(2);
    auto a = torch::randn({3, 5}, torch::kFloat64).requires_grad_(true);
    auto p = torch::randn({3, 5}, torch::kFloat64).requires_grad_(true);
    auto n = torch::randn({3, 2, 5}, torch::kFloat64).requires_grad_(true);
    auto va = (torch::rand({3, 1}, torch::kFloat64) + 0.2).requires_grad_(true);
    auto vp = (torch::rand({3, 1}, torch::kFloat64) + 0.2).requires_grad_(true);
    auto vn = (torch::rand({3, 2, 1}, torch::kFloat64) + 0.2).requires_grad_(true);
    BtlOptions o;
    o.kl_weight = 1e-2;  // large enough that the KL term's gradient shows
    o.margin = 0.5;
    auto loss = [&]() { return bayesian_triplet_loss(a, va, p, vp, n, vn, {}, o); };
    loss().backward();
    const double h = 1e-6;
    int checked = 0;
    for (torch::Tensor* x : {&a, &p, &n, &va, &vp, &vn}) {
      const torch::Tensor g = x->grad().clone().view(-1);
      auto flat = x->detach().view(-1);
      for (int64_t i = 0; i < flat.numel(); ++i) {
        const double x0 = flat[i].item<double>();
        double up, down;
        {
          torch::NoGradGuard ng;
          flat[i] = x0 + h;
          up = loss().item<double>();
          flat[i] = x0 - h;
          down = loss().item<double>();
          flat[i] = x0;
        }
        const double fd = (up - down) / (2 * h);
        QVERIFY2(std::fabs(fd - g[i].item<double>()) < 1e-6 * std::max(1.0, std::fabs(fd)),
                 qPrintable(QString("element %1: fd %2 autograd %3")
                                .arg(i)
                                .arg(fd, 0, 'g', 10)
                                .arg(g[i].item<double>(), 0, 'g', 10)));
        ++checked;
      }
    }
    QCOMPARE(checked, 15 + 15 + 30 + 3 + 3 + 6);
  }

  void mlsScoreIsTheFormula() {
    torch::manual_seed(3);
    const auto mu1 = torch::randn({4, 6}, torch::kFloat64),
               mu2 = torch::randn({4, 6}, torch::kFloat64);
    const auto s1 = torch::rand({4, 6}, torch::kFloat64) + 0.05;
    const auto s2 = torch::rand({4, 6}, torch::kFloat64) + 0.05;
    const auto score = mls_score(mu1, s1, mu2, s2);
    for (int b = 0; b < 4; ++b) {
      double expected = 0;
      for (int d = 0; d < 6; ++d) {
        const double v = s1[b][d].item<double>() + s2[b][d].item<double>();
        const double diff = mu1[b][d].item<double>() - mu2[b][d].item<double>();
        expected -= diff * diff / v + std::log(v);
      }
      QVERIFY(std::fabs(score[b].item<double>() - expected) < 1e-12);
    }
    QVERIFY(std::fabs(mls_loss(mu1, s1, mu2, s2).item<double>() + score.mean().item<double>()) <
            1e-12);
  }

  void mcDropoutPassesDifferAndVarianceGrowsWithP() {
    torch::manual_seed(4);
    const auto x = torch::randn({3, 3, 64, 64});
    PlaceNet plain = small_net(0);
    PlaceNet drop = small_net(0.2);
    // Same state names and shapes: dropout is functional.
    QCOMPARE(state_names(*drop), state_names(*plain));
    plain->eval();
    drop->eval();  // dropout stays active in eval mode (MC Dropout)
    torch::NoGradGuard ng;
    QVERIFY(torch::equal(plain->forward(x).mu, plain->forward(x).mu));
    const auto m1 = drop->forward(x).mu, m2 = drop->forward(x).mu;
    QVERIFY(!torch::allclose(m1, m2));
    auto spread = [&](double p) {
      PlaceNet n = small_net(p);
      n->eval();
      std::vector<torch::Tensor> mus;
      for (int i = 0; i < 20; ++i) mus.push_back(n->forward(x).mu);
      const auto all = torch::stack(mus);
      return (all - all.mean(0, true)).square().mean().item<double>();
    };
    const double v0 = spread(0.0), v1 = spread(0.05), v2 = spread(0.2), v3 = spread(0.5);
    qInfo("mean per-dimension variance of 20 passes: p=0 %.3g, 0.05 %.3g, 0.2 %.3g, 0.5 %.3g", v0,
          v1, v2, v3);
    QCOMPARE(v0, 0.0);
    QVERIFY(v1 > 0 && v1 < v2 && v2 < v3);
  }

  void btlHeadHasOneVarianceColumn() {
    PlaceNet net = small_net(0, true);
    QCOMPARE(net->sigma_dim(), int64_t(1));
    net->eval();
    torch::NoGradGuard ng;
    const auto out = net->forward(torch::randn({2, 3, 64, 64}));
    QCOMPARE(out.s.sizes().vec(), (std::vector<int64_t>{2, 1}));
    QVERIFY((out.s > 0).all().item<bool>());
  }
};

QTEST_APPLESS_MAIN(BaselinesModelTest)
#include "baselines_model_test.moc"
