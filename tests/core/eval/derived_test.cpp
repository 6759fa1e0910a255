// Hand-computed cases for the training-free uncertainties (L2, PA, SUE:
// core/eval/derived_uncertainty.h) and the top-1 decision metrics (AUC-PR,
// recall at 100% precision, extended precision: core/eval/decision.h). Each
// expected value is worked out in the comment beside it.

#include <QtTest>

#include <cmath>

#include "core/eval/decision.h"
#include "core/eval/derived_uncertainty.h"
#include "core/eval/evaluation.h"
#include "tests/support/expect_error.h"

using namespace stun;

namespace {

Retrieval retrieval(const std::vector<std::vector<int64_t>>& preds,
                    const std::vector<std::vector<float>>& dists) {
  Retrieval r;
  const int64_t k = int64_t(preds.front().size());
  r.preds = MatrixI64(int64_t(preds.size()), k);
  r.dists = MatrixF(int64_t(preds.size()), k);
  for (size_t q = 0; q < preds.size(); ++q) {
    for (int64_t i = 0; i < k; ++i) {
      r.preds(int64_t(q), i) = preds[q][size_t(i)];
      r.dists(int64_t(q), i) = dists[q][size_t(i)];
    }
  }
  return r;
}

MatrixD positions(const std::vector<std::pair<double, double>>& p) {
  MatrixD m(int64_t(p.size()), 2);
  for (size_t i = 0; i < p.size(); ++i) {
    m(int64_t(i), 0) = p[i].first;
    m(int64_t(i), 1) = p[i].second;
  }
  return m;
}

std::vector<int64_t> all(size_t n) {
  std::vector<int64_t> q(n);
  for (size_t i = 0; i < n; ++i) q[i] = int64_t(i);
  return q;
}

}  // namespace

class DerivedTest : public QObject {
  Q_OBJECT
 private Q_SLOTS:
  void kinds_parse() {
    QCOMPARE(parse_derived_kinds("l2,pa,sue").size(), size_t(3));
    QCOMPARE(parse_derived_kinds("all").size(), size_t(3));
    QVERIFY(parse_derived_kinds("none").empty());
    const auto one = parse_derived_kinds("sue,sue");
    QCOMPARE(one.size(), size_t(1));
    QVERIFY(one.front() == DerivedKind::SUE);
    EXPECT_STUN_ERROR(parse_derived_kinds("l2,lowe"), "lowe", "unknown derived uncertainty");
    QCOMPARE(to_string(DerivedKind::PA), std::string("pa"));
    QCOMPARE(derived_min_k(DerivedKind::SUE), int64_t(1));
    QCOMPARE(derived_min_k(DerivedKind::PA), int64_t(2));
  }

  void l2_is_the_top1_distance() {
    // Squared distances 4 and 0.25: distances 2 and 0.5.
    const Retrieval r = retrieval({{0, 1}, {1, 0}}, {{4.0f, 9.0f}, {0.25f, 1.0f}});
    const auto u = l2_uncertainty(r);
    QCOMPARE(u[0], 2.0);
    QCOMPARE(u[1], 0.5);
  }

  void pa_and_its_edge_cases() {
    // Squared distances 1 and 4: d1/d2 = 1/2; d2 = 0 (so d1 = 0): two
    // duplicates, PA = 1; equal distances: 1.
    const Retrieval r =
        retrieval({{0, 1}, {1, 0}, {0, 1}}, {{1.0f, 4.0f}, {0.0f, 0.0f}, {2.0f, 2.0f}});
    const auto u = pa_uncertainty(r);
    QCOMPARE(u[0], 0.5);
    QCOMPARE(u[1], 1.0);
    QCOMPARE(u[2], 1.0);
    // Fewer than two neighbours: refused, saying what it needs.
    const Retrieval one = retrieval({{0}}, {{1.0f}});
    EXPECT_STUN_ERROR(pa_uncertainty(one), "PA", "K = 1");
  }

  void sue_equal_weights_and_the_signed_cap() {
    // slope 0: weights 1/2 each; positions (0,0) and (10,0): mean (5,0),
    // easting variance 1/2*25 + 1/2*25 = 25, northing 0: SUE = 12.5.
    const MatrixD utm = positions({{0, 0}, {10, 0}, {0, 1000}});
    const Retrieval r = retrieval({{0, 1}}, {{0.0f, 0.5f}});
    SueOptions o;
    o.k = 2;
    o.slope = 0.0;
    QCOMPARE(sue_uncertainty(r, utm, o)[0], 12.5);
    // The cap applies to the signed offset, min(3, dx): -5 stays, +5 becomes
    // 3: 1/2*25 + 1/2*9 = 17, SUE = 8.5.
    o.cap_m = 3.0;
    QCOMPARE(sue_uncertainty(r, utm, o)[0], 8.5);
  }

  void sue_weights_by_distance() {
    // Squared distances 0 and 0.01, so d = 0 and 0.1; slope 100: weights
    // 1/(1+e^-10) and e^-10/(1+e^-10); two points 10 m apart have weighted
    // variance w1*w2*100 in easting, 0 in northing: SUE = w1*w2*50.
    const MatrixD utm = positions({{0, 0}, {10, 0}});
    const Retrieval r = retrieval({{0, 1}}, {{0.0f, 0.01f}});
    SueOptions o;
    o.k = 2;
    o.slope = 100.0;
    const double d2 = std::sqrt(double(0.01f));
    const double w2 = std::exp(-100.0 * d2) / (1.0 + std::exp(-100.0 * d2));
    const double expected = (1.0 - w2) * w2 * 50.0;
    QVERIFY(std::fabs(sue_uncertainty(r, utm, o)[0] - expected) < 1e-12);
    // squared: the weights read d^2 (SUE's script on faiss output).
    o.squared = true;
    const double v2 = std::exp(-100.0 * double(0.01f)) / (1.0 + std::exp(-100.0 * double(0.01f)));
    QVERIFY(std::fabs(sue_uncertainty(r, utm, o)[0] - (1.0 - v2) * v2 * 50.0) < 1e-9);
    o.squared = false;
    // The same when every weight would underflow in exp(-slope * d):
    // exp(-1000 * 1.97) is 0 in double; the shifted form is not.
    const Retrieval far = retrieval({{0, 1}}, {{3.9f, 3.95f}});
    o.slope = 1000.0;
    const double u = sue_uncertainty(far, utm, o)[0];
    const double w = std::exp(-1000.0 * (std::sqrt(double(3.95f)) - std::sqrt(double(3.9f))));
    QVERIFY(std::isfinite(u));
    QVERIFY(std::fabs(u - w / ((1 + w) * (1 + w)) * 50.0) < 1e-12);
    // Only the top k take part: a third neighbour 1 km away does not count.
    const MatrixD utm3 = positions({{0, 0}, {10, 0}, {1000, 0}});
    const Retrieval three = retrieval({{0, 1, 2}}, {{0.0f, 0.01f, 0.02f}});
    o.slope = 100.0;
    QVERIFY(std::fabs(sue_uncertainty(three, utm3, o)[0] - expected) < 1e-12);
    // k above K: the K stored matches.
    o.k = 3;
    const double with3 = sue_uncertainty(three, utm3, o)[0];
    QVERIFY(with3 > expected);
    o.k = 10;
    QCOMPARE(sue_uncertainty(three, utm3, o)[0], with3);
  }

  void decision_with_ties() {
    // u = 0.1, 0.2, 0.2, 0.3, 0.4; correct 1, 1, 0, 1, 0 (3 correct).
    // Thresholds: 0.1 -> P 1, R 1/3; 0.2 (two queries together) -> P 2/3,
    // R 2/3; 0.3 -> P 3/4, R 1; 0.4 -> P 3/5, R 1.
    // AUC from (0, 1): 1/3*1 + 1/3*(1+2/3)/2 + 1/3*(2/3+3/4)/2 + 0
    //                = 24/72 + 20/72 + 17/72 = 61/72.
    // The ranking (ties by query index) starts 0, 1 (right), 2 (wrong):
    // R@100%P = 2/3, P at R0 = 1, EP = (1 + 2/3)/2 = 5/6.
    // Query 5 is not evaluated (no positive): it must not count.
    const std::vector<double> u{0.1, 0.2, 0.2, 0.3, 0.4, 0.0};
    const std::vector<char> c{1, 1, 0, 1, 0, 0};
    const DecisionCurve d = decision_curve(u, c, all(5));
    QCOMPARE(d.threshold.size(), size_t(4));
    QCOMPARE(d.num_correct, int64_t(3));
    QVERIFY(std::fabs(d.precision[1] - 2.0 / 3.0) < 1e-12);
    QVERIFY(std::fabs(d.recall[1] - 2.0 / 3.0) < 1e-12);
    QVERIFY(std::fabs(d.auc_pr - 61.0 / 72.0) < 1e-12);
    QVERIFY(std::fabs(d.recall_at_100p - 2.0 / 3.0) < 1e-12);
    QCOMPARE(d.precision_at_r0, 1.0);
    QVERIFY(std::fabs(d.ep - 5.0 / 6.0) < 1e-12);
    // AUROC over the 3 x 2 correct-wrong pairs: (0.1, 0.2) 1, (0.1, 0.4) 1,
    // (0.2, 0.2) a tie 1/2, (0.2, 0.4) 1, (0.3, 0.2) 0, (0.3, 0.4) 1: 4.5 / 6.
    QVERIFY(std::fabs(d.auroc - 0.75) < 1e-12);
  }

  void decision_first_tie_holds_a_wrong_match() {
    // u = 0.5, 0.5, 0.9; correct 1, 0, 1. Thresholds 0.5 -> P 1/2, R 1/2;
    // 0.9 -> P 2/3, R 1. AUC = 1/2*(1+1/2)/2 + 1/2*(1/2+2/3)/2 = 3/8 + 7/24
    // = 2/3. The ranking breaks the tie by query index: query 0 (right)
    // first, then query 1 (wrong): R@100%P = 1/2, P at R0 = 1, EP = 3/4.
    const DecisionCurve d = decision_curve({0.5, 0.5, 0.9}, {1, 0, 1}, all(3));
    QVERIFY(std::fabs(d.auc_pr - 2.0 / 3.0) < 1e-12);
    QCOMPARE(d.recall_at_100p, 0.5);
    QCOMPARE(d.precision_at_r0, 1.0);
    QCOMPARE(d.ep, 0.75);
    // AUROC: (0.5 right, 0.5 wrong) a tie 1/2, (0.9, 0.5) 0: 1/4. Ties are
    // not broken by index here, as in roc_auc_score.
    QCOMPARE(d.auroc, 0.25);
    // The wrong one first by index: the same AUC-PR, R@100%P = 0, EP = 0.
    const DecisionCurve w = decision_curve({0.5, 0.5, 0.9}, {0, 1, 1}, all(3));
    QVERIFY(std::fabs(w.auc_pr - 2.0 / 3.0) < 1e-12);
    QCOMPARE(w.recall_at_100p, 0.0);
    QCOMPARE(w.precision_at_r0, 0.0);
    QCOMPARE(w.ep, 0.0);
    QCOMPARE(w.auroc, 0.25);
  }

  void decision_all_correct_all_wrong_single() {
    const DecisionCurve right = decision_curve({3, 1, 2}, {1, 1, 1}, all(3));
    QCOMPARE(right.auc_pr, 1.0);
    QCOMPARE(right.recall_at_100p, 1.0);
    QCOMPARE(right.ep, 1.0);
    QVERIFY(std::isnan(right.auroc));  // no wrong query: no pair to order
    // No correct match: no threshold accepts one; every number 0.
    const DecisionCurve wrong = decision_curve({3, 1, 2}, {0, 0, 0}, all(3));
    QCOMPARE(wrong.auc_pr, 0.0);
    QCOMPARE(wrong.recall_at_100p, 0.0);
    QCOMPARE(wrong.precision_at_r0, 0.0);
    QCOMPARE(wrong.ep, 0.0);
    QVERIFY(std::isnan(wrong.auroc));
    const DecisionCurve one = decision_curve({0.7}, {1}, all(1));
    QCOMPARE(one.auc_pr, 1.0);
    QCOMPARE(one.ep, 1.0);
    const DecisionCurve one_wrong = decision_curve({0.7}, {0}, all(1));
    QCOMPARE(one_wrong.auc_pr, 0.0);
    QCOMPARE(one_wrong.ep, 0.0);
    // All tied: one threshold accepting everything at P 2/3, R 1: AUC-PR
    // from (0, 1) to (1, 2/3) = 5/6.
    const DecisionCurve tied = decision_curve({1, 1, 1}, {1, 0, 1}, all(3));
    QCOMPARE(tied.threshold.size(), size_t(1));
    QVERIFY(std::fabs(tied.auc_pr - (1.0 + 2.0 / 3.0) / 2.0) < 1e-12);
    QCOMPARE(tied.auroc, 0.5);  // every pair a tie: chance
    // Perfect and reversed orders.
    QCOMPARE(decision_curve({0.1, 0.2, 0.8, 0.9}, {1, 1, 0, 0}, all(4)).auroc, 1.0);
    QCOMPARE(decision_curve({0.1, 0.2, 0.8, 0.9}, {0, 0, 1, 1}, all(4)).auroc, 0.0);
    EXPECT_STUN_ERROR(decision_curve({}, {}, {}), "decision metrics", "at least one");
    EXPECT_STUN_ERROR(decision_curve({NAN}, {1}, all(1)), "query 0", "non-finite");
  }

  void evaluate_method_u_uses_the_values_as_given() {
    // Two queries, K = 1; u given directly (no reduction): cleaning drops
    // the more uncertain one, the decision metrics rank by it.
    const Retrieval r = retrieval({{0}, {5}}, {{1.0f}, {2.0f}});
    Positives p;
    p.indices = {0, 1};
    p.offsets = {0, 1, 2};
    EvalOptions o;
    o.n_values = {1};
    const std::vector<double> u{-3.0, 7.0};  // any finite value, even negative
    const MethodEvaluation e = evaluate_method_u(r, p, &u, o);
    QVERIFY(e.has_uncertainty);
    QCOMPARE(e.u, u);
    // Query 0 (u -3) is right, query 1 (u 7) wrong: thresholds -3 -> P 1,
    // R 1; 7 -> P 1/2, R 1. AUC-PR 1, R@100%P 1, EP 1.
    QCOMPARE(e.decision.auc_pr, 1.0);
    QCOMPARE(e.decision.recall_at_100p, 1.0);
    QCOMPARE(e.cleaning.recall1.size(), size_t(10));
    const std::vector<double> bad{1.0};
    EXPECT_STUN_ERROR(evaluate_method_u(r, p, &bad, o), "1 values", "2 queries");
  }
};

QTEST_APPLESS_MAIN(DerivedTest)
#include "derived_test.moc"
