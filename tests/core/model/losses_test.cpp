// Every loss against a hand-computed value on tiny tensors (the arithmetic is
// in the comments), masks for tuples with fewer negatives, both reductions,
// both student forms with and without the clamp shift, and gradients.
//
// Distances carry pairwise_distance's 1e-6 offset, so comparisons allow 1e-5.

#include <QtTest>

#include <cmath>

#include "core/model/losses.h"
#include "core/util/error.h"

using namespace stun;

namespace {

torch::Tensor t2(std::initializer_list<std::initializer_list<float>> rows) {
  std::vector<float> flat;
  int64_t cols = 0;
  for (const auto& r : rows) {
    cols = int64_t(r.size());
    flat.insert(flat.end(), r.begin(), r.end());
  }
  return torch::tensor(flat).reshape({int64_t(rows.size()), cols});
}

double value(const torch::Tensor& t) { return t.item<double>(); }

bool close(double a, double b, double tol = 1e-5) { return std::abs(a - b) <= tol; }

#define QCLOSE(actual, expected)                                                                  \
  do {                                                                                            \
    const double a_ = (actual), e_ = (expected);                                                  \
    if (!close(a_, e_))                                                                           \
      QFAIL(qPrintable(                                                                           \
          QString("%1 = %2, expected %3").arg(#actual).arg(a_, 0, 'g', 10).arg(e_, 0, 'g', 10))); \
  } while (0)

// One tuple in 2-D: a = (0,0), p = (0.3,0) -> d(a,p) = 0.3;
// negatives n1 = (0.35,0) -> 0.35, n2 = (0,0.5) -> 0.5, n3 = (0.6,0.8) -> 1.0.
struct OneTuple {
  torch::Tensor a = t2({{0, 0}});
  torch::Tensor p = t2({{0.3f, 0}});
  torch::Tensor n = t2({{0.35f, 0}, {0, 0.5f}, {0.6f, 0.8f}}).unsqueeze(0);  // [1, 3, 2]
};

}  // namespace

class LossesTest : public QObject {
  Q_OBJECT
 private slots:
  void triplet_data() {
    QTest::addColumn<double>("margin");
    QTest::addColumn<double>("expected");
    // d(a,p) - d(a,n) + m = 0.3 - {0.35, 0.5, 1.0} + m.
    // m = 0.1: {0.05, -0.1, -0.6} -> relu sum 0.05, / 3 negatives = 0.016667.
    QTest::newRow("m=0.1") << 0.1 << 0.05 / 3;
    // m = 0.3: {0.25, 0.1, -0.4} -> 0.35 / 3 = 0.116667.
    QTest::newRow("m=0.3") << 0.3 << 0.35 / 3;
    // m = 0.01: all negative -> 0.
    QTest::newRow("m=0.01") << 0.01 << 0.0;
  }
  void triplet() {
    QFETCH(double, margin);
    QFETCH(double, expected);
    OneTuple t;
    QCLOSE(value(triplet_loss(t.a, t.p, t.n, {}, margin)), expected);
  }

  void tripletWithFewerNegatives() {
    // Tuple 0 as OneTuple (3 negatives): 0.05 / 3.
    // Tuple 1: a = (1,0), p = (1,0.2) -> 0.2; negatives (1,0.25) -> 0.25 and a
    // padding slot (masked out) that would otherwise add 0.2 - 0 + 0.1 = 0.3:
    //   relu(0.2 - 0.25 + 0.1) = 0.05, / 1 negative = 0.05.
    // Mean over tuples: (0.016667 + 0.05) / 2 = 0.033333.
    // Pooled (released code): (0.05 + 0.05) / (3 + 1) = 0.025.
    OneTuple t;
    const torch::Tensor a = torch::cat({t.a, t2({{1, 0}})});
    const torch::Tensor p = torch::cat({t.p, t2({{1, 0.2f}})});
    const torch::Tensor n1 = t2({{1, 0.25f}, {1, 0}, {1, 0}}).unsqueeze(0);
    const torch::Tensor n = torch::cat({t.n, n1});
    const torch::Tensor mask =
        torch::tensor({true, true, true, true, false, false}).reshape({2, 3});
    QCLOSE(value(triplet_loss(a, p, n, mask)), (0.05 / 3 + 0.05) / 2);
    QCLOSE(value(triplet_loss(a, p, n, mask, 0.1, TupleReduction::kPooled)), 0.1 / 4);
    // Without the mask the padding counts: tuple 1 = (0.05 + 0.3 + 0.3) / 3.
    QCLOSE(value(triplet_loss(a, p, n)), (0.05 / 3 + 0.65 / 3) / 2);
  }

  void tripletNeedsANegative() {
    OneTuple t;
    const torch::Tensor none = torch::zeros({1, 3}, torch::kBool);
    QVERIFY_THROWS_EXCEPTION(std::exception, triplet_loss(t.a, t.p, t.n, none));
  }

  void contrastive_data() {
    QTest::addColumn<double>("margin");
    QTest::addColumn<double>("expected");
    // positive 0.5 * 0.3^2 = 0.045.
    // m = 0.4: negatives 0.5 * relu(0.4 - {0.35, 0.5, 1.0})^2 = {0.00125, 0, 0}
    //   (m - d < 0 for the last two) -> (0.045 + 0.00125) / (1 + 3) = 0.0115625.
    QTest::newRow("m=0.4") << 0.4 << (0.045 + 0.00125) / 4;
    // m = 0.6: 0.5 * {0.25^2, 0.1^2, 0} = {0.03125, 0.005, 0} -> 0.08125 / 4.
    QTest::newRow("m=0.6") << 0.6 << (0.045 + 0.03125 + 0.005) / 4;
    // m = 0.2: every m - d < 0 -> only the positive: 0.045 / 4.
    QTest::newRow("all m-d<0") << 0.2 << 0.045 / 4;
  }
  void contrastive() {
    QFETCH(double, margin);
    QFETCH(double, expected);
    OneTuple t;
    QCLOSE(value(contrastive_loss(t.a, t.p, t.n, {}, margin)), expected);
  }

  void contrastiveWithMask() {
    // Only n1 real: (0.045 + 0.00125) / (1 + 1) = 0.023125.
    OneTuple t;
    const torch::Tensor mask = torch::tensor({true, false, false}).reshape({1, 3});
    QCLOSE(value(contrastive_loss(t.a, t.p, t.n, mask)), (0.045 + 0.00125) / 2);
  }

  void quadruplet() {
    // n2 = (-0.4, 0): d(n, n2) for n1, n2, n3 = 0.75, sqrt(0.16 + 0.25) = 0.640312,
    // sqrt(1.0^2 + 0.8^2) = 1.280625.
    // First terms: relu(0.3 - {0.35, 0.5, 1.0} + 0.1) = {0.05, 0, 0}.
    // Second terms: relu(0.3 - {0.75, 0.640312, 1.280625} + 0.1) = 0; with
    // m2 = 0.5: {0.05, 0.159688, 0}.
    // m1 = m2 = 0.1: 0.05 / (2 * 3) = 0.0083333.
    // m2 = 0.5:     (0.05 + 0.05 + 0.159688) / 6 = 0.0432813.
    OneTuple t;
    const torch::Tensor n2 = t2({{-0.4f, 0}});
    QCLOSE(value(quadruplet_loss(t.a, t.p, t.n, n2)), 0.05 / 6);
    const double d = std::sqrt(0.16 + 0.25);
    QCLOSE(value(quadruplet_loss(t.a, t.p, t.n, n2, {}, 0.1, 0.5)), (0.05 + 0.05 + (0.8 - d)) / 6);
  }

  void studentReference_data() {
    QTest::addColumn<bool>("shift");
    QTest::addColumn<double>("expected");
    // mu_S - mu_T: image 0 (0.3, 0.4) -> delta 0.5; image 1 (0, 0) -> delta 0.
    // s = [[0.01, 0.05], [0.2, 0.0]].
    // Shifted (triplet teacher): s' = clamp(10 s + 0.2, 0, 1) = [[0.3, 0.7], [1, 0.2]].
    //   image 0: 0.5 e^-0.3 + 0.3 + 0.5 e^-0.7 + 0.7; image 1: 0 + 1 + 0 + 0.2.
    //   mean of the four = (0.5 (e^-0.3 + e^-0.7) + 2.2) / 4.
    const double shifted = (0.5 * (std::exp(-0.3) + std::exp(-0.7)) + 2.2) / 4;
    QTest::newRow("triplet teacher: shift") << true << shifted;
    // Unshifted (contrastive teacher): s' = s:
    //   (0.5 (e^-0.01 + e^-0.05) + 0.01 + 0.05 + 0.2 + 0) / 4.
    const double plain = (0.5 * (std::exp(-0.01) + std::exp(-0.05)) + 0.26) / 4;
    QTest::newRow("contrastive teacher: no shift") << false << plain;
  }
  void studentReference() {
    QFETCH(bool, shift);
    QFETCH(double, expected);
    const torch::Tensor mu_t = t2({{0.1f, 0.2f}, {0.5f, 0.5f}});
    const torch::Tensor mu_s = mu_t + t2({{0.3f, 0.4f}, {0, 0}});
    const torch::Tensor s = t2({{0.01f, 0.05f}, {0.2f, 0.0f}});
    QCLOSE(value(student_loss_reference(mu_s, mu_t, s, shift)), expected);
    const TeacherLoss teacher = shift ? TeacherLoss::kTriplet : TeacherLoss::kContrastive;
    QCLOSE(value(student_loss(StudentLossForm::kReference, mu_s, mu_t, s, teacher)), expected);
  }

  void studentShiftPerTeacher() {
    QVERIFY(student_shift_for(TeacherLoss::kTriplet));
    QVERIFY(student_shift_for(TeacherLoss::kQuadruplet));
    QVERIFY(!student_shift_for(TeacherLoss::kContrastive));
  }

  void studentGaussianNll() {
    // diff = [[0.3, 0.4], [0, 0.2]], log sigma^2 = s = [[0, ln 2], [-1, 0.5]].
    // image 0: 0.09 / 2 + 0 + 0.16 / (2 * 2) + 0.5 ln 2 = 0.045 + 0.04 + 0.346574
    // image 1: 0 - 0.5 + 0.04 / (2 e^0.5) + 0.25 = -0.25 + 0.0121306
    // mean = (0.431574 - 0.237869) / 2.
    const torch::Tensor mu_t = t2({{0, 0}, {0.1f, 0.1f}});
    const torch::Tensor mu_s = mu_t + t2({{0.3f, 0.4f}, {0, 0.2f}});
    const torch::Tensor s = t2({{0, float(std::log(2.0))}, {-1, 0.5f}});
    const double img0 = 0.045 + 0.04 + 0.5 * std::log(2.0);
    const double img1 = -0.5 + 0.04 / (2 * std::exp(0.5)) + 0.25;
    QCLOSE(value(student_loss_gaussian_nll(mu_s, mu_t, s)), (img0 + img1) / 2);
    QCLOSE(value(student_loss(StudentLossForm::kGaussianNll, mu_s, mu_t, s, TeacherLoss::kTriplet)),
           (img0 + img1) / 2);
  }

  void sigmaSqIsExpOfTheRawHead() {
    const torch::Tensor s = torch::tensor({0.0f, 0.5f, 1.0f});
    const torch::Tensor sig = sigma_sq_from_head(s);
    QCLOSE(sig[0].item<double>(), 1.0);
    QCLOSE(sig[1].item<double>(), std::exp(0.5));
    QCLOSE(sig[2].item<double>(), std::exp(1.0));
  }

  void gradientsFlowAndAreFinite() {
    torch::manual_seed(3);
    const int64_t B = 3, N = 4, D = 8;
    auto unit = [](torch::Tensor x) { return (x / x.norm(2, -1, true)).detach(); };
    torch::Tensor a = unit(torch::randn({B, D})).requires_grad_(true);
    // positive identical to the anchor for tuple 0: the 1e-6 offset keeps d's gradient finite.
    torch::Tensor p0 = unit(torch::randn({B, D}));
    p0[0] = a[0].detach();
    torch::Tensor p = p0.clone().requires_grad_(true);
    torch::Tensor n = unit(torch::randn({B, N, D})).requires_grad_(true);
    torch::Tensor n2 = unit(torch::randn({B, D})).requires_grad_(true);
    const torch::Tensor mask =
        torch::tensor({1, 1, 1, 1, 1, 1, 0, 0, 1, 0, 0, 0}).reshape({B, N}) > 0;
    // Large margins so every hinge is active and gradients are non-zero.
    const std::vector<torch::Tensor> losses = {contrastive_loss(a, p, n, mask, 2.5),
                                               triplet_loss(a, p, n, mask, 2.5),
                                               quadruplet_loss(a, p, n, n2, mask, 2.5, 2.5)};
    for (const torch::Tensor& loss : losses) {
      for (torch::Tensor* t : {&a, &p, &n, &n2})
        if (t->grad().defined()) t->mutable_grad().zero_();
      loss.backward();
      QVERIFY(std::isfinite(loss.item<double>()));
      for (torch::Tensor* t : {&a, &p, &n}) {
        QVERIFY(t->grad().defined());
        QVERIFY(torch::isfinite(t->grad()).all().item<bool>());
        QVERIFY(t->grad().abs().sum().item<double>() > 0);
      }
      // Masked-out negative slots get no gradient.
      QCOMPARE(n.grad()[2][3].abs().sum().item<double>(), 0.0);
    }
    QVERIFY(n2.grad().abs().sum().item<double>() > 0);

    // Student losses, including an image whose student and teacher agree
    // exactly (delta = 0, the norm's gradient there is taken as 0).
    torch::Tensor mu_t = unit(torch::randn({B, D}));
    torch::Tensor mu_s0 = unit(torch::randn({B, D}));
    mu_s0[1] = mu_t[1];
    for (StudentLossForm form : {StudentLossForm::kReference, StudentLossForm::kGaussianNll}) {
      torch::Tensor mu_s = mu_s0.clone().requires_grad_(true);
      torch::Tensor s = torch::rand({B, D}).requires_grad_(true);
      const torch::Tensor loss = student_loss(form, mu_s, mu_t, s, TeacherLoss::kContrastive);
      loss.backward();
      QVERIFY(std::isfinite(loss.item<double>()));
      QVERIFY(torch::isfinite(mu_s.grad()).all().item<bool>());
      QVERIFY(torch::isfinite(s.grad()).all().item<bool>());
      QVERIFY(s.grad().abs().sum().item<double>() > 0);
      QVERIFY(mu_s.grad()[0].abs().sum().item<double>() > 0);
    }
  }

  void namesRoundTrip() {
    for (TeacherLoss l :
         {TeacherLoss::kContrastive, TeacherLoss::kTriplet, TeacherLoss::kQuadruplet})
      QVERIFY(teacher_loss_from_string(to_string(l)) == l);
    QVERIFY(student_loss_form_from_string("gaussian-nll") == StudentLossForm::kGaussianNll);
    QVERIFY(student_loss_form_from_string("reference") == StudentLossForm::kReference);
    QVERIFY_THROWS_EXCEPTION(StunError, teacher_loss_from_string("hinge"));
    QVERIFY_THROWS_EXCEPTION(StunError, student_loss_form_from_string("nll"));
    QCOMPARE(default_margin(TeacherLoss::kContrastive), 0.4);
    QCOMPARE(default_margin(TeacherLoss::kTriplet), 0.1);
    QCOMPARE(default_margin(TeacherLoss::kQuadruplet), 0.1);
  }
};

QTEST_APPLESS_MAIN(LossesTest)
#include "losses_test.moc"
