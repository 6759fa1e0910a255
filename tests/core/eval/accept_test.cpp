// core/eval/accept.h: the incomplete beta function and the Clopper-Pearson
// bound against closed forms, conformal selection by hand, and the two
// guarantees checked empirically over many random calibration/study splits
// of synthetic scores.

#include <QtTest>

#include <cmath>
#include <random>

#include "core/eval/accept.h"
#include "tests/support/expect_error.h"

using namespace stun;

namespace {

// Scores from N(0, 1); a query is correct with probability
// 1 / (1 + exp(2 s)): the more certain (lower score), the likelier right.
ScoredQueries synthetic(std::mt19937_64& rng, int n) {
  std::normal_distribution<double> score(0.0, 1.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  ScoredQueries s;
  for (int i = 0; i < n; ++i) {
    const double v = score(rng);
    s.score.push_back(v);
    s.correct.push_back(unit(rng) < 1.0 / (1.0 + std::exp(2.0 * v)) ? 1 : 0);
  }
  return s;
}

}  // namespace

class AcceptTest : public QObject {
  Q_OBJECT

 private slots:
  void incompleteBetaMatchesClosedForms() {
    for (double x : {0.0, 0.1, 0.37, 0.5, 0.9, 1.0}) {
      QVERIFY(std::fabs(incomplete_beta(1, 1, x) - x) < 1e-12);
      QVERIFY(std::fabs(incomplete_beta(3, 1, x) - std::pow(x, 3)) < 1e-12);
      QVERIFY(std::fabs(incomplete_beta(1, 4, x) - (1 - std::pow(1 - x, 4))) < 1e-12);
    }
    QVERIFY(std::fabs(incomplete_beta(7.5, 7.5, 0.5) - 0.5) < 1e-12);
    // I_x(2, 3) = 6x^2/2 - 8x^3/3... directly: 6x^2 - 8x^3 + 3x^4.
    const double x = 0.3;
    QVERIFY(std::fabs(incomplete_beta(2, 3, x) - (6 * x * x - 8 * x * x * x + 3 * x * x * x * x)) <
            1e-12);
  }

  void clopperPearsonMatchesClosedForms() {
    // No failure in n: the bound solves (1 - p)^n = level.
    for (int n : {1, 10, 100, 1000})
      QVERIFY(std::fabs(clopper_pearson_upper(0, n, 0.05) - (1 - std::pow(0.05, 1.0 / n))) < 1e-9);
    // n - 1 failures in n: P(X <= n - 1) = 1 - p^n = level.
    QVERIFY(std::fabs(clopper_pearson_upper(9, 10, 0.05) - std::pow(0.95, 0.1)) < 1e-9);
    QCOMPARE(clopper_pearson_upper(5, 5, 0.05), 1.0);
    QCOMPARE(clopper_pearson_upper(0, 0, 0.05), 1.0);
    // The bound is above the observed rate and shrinks with more data.
    const double b100 = clopper_pearson_upper(10, 100, 0.05);
    const double b1000 = clopper_pearson_upper(100, 1000, 0.05);
    QVERIFY(b100 > 0.1 && b1000 > 0.1 && b1000 < b100);
  }

  void conformalSelectionByHand() {
    // Calibration: scores 1..9, the ones at 3, 6 and 9 wrong (n = 9).
    ScoredQueries cal{{1, 2, 3, 4, 5, 6, 7, 8, 9}, {1, 1, 0, 1, 1, 0, 1, 1, 0}};
    // Study: 0.5, 0.6, 0.7 (no wrong calibration score at or below: p =
    // 1/10 each) and 10 (three: p = 4/10); m = 4. BH at alpha 0.2: p_(4) =
    // 0.4 <= 0.2? no; p_(3) = 0.1 <= 0.2 * 3/4 = 0.15: r = 3, the three
    // with p = 0.1 accepted.
    ScoredQueries study{{0.5, 0.6, 0.7, 10}, {1, 0, 1, 0}};
    const AcceptResult r = conformal_selection(cal, study, 0.2);
    QCOMPARE(r.accepted, (std::vector<char>{1, 1, 1, 0}));
    QVERIFY(r.any);
    QCOMPARE(r.threshold, 0.7);
    QCOMPARE(r.num_accepted, int64_t(3));
    QCOMPARE(r.num_accepted_wrong, int64_t(1));
    QVERIFY(std::fabs(r.realized_fdr - 1.0 / 3.0) < 1e-12);
    QCOMPARE(r.power, 1.0);
    QCOMPARE(r.accepted_fraction, 0.75);
    // alpha 0.5: p_(4) = 0.4 <= 0.5, every query accepted.
    const AcceptResult loose = conformal_selection(cal, study, 0.5);
    QCOMPARE(loose.accepted, (std::vector<char>{1, 1, 1, 1}));
    QCOMPARE(loose.realized_fdr, 0.5);
    // alpha 0.1: p_(1) = 0.1 > 0.1 / 4, nothing.
    const AcceptResult strict = conformal_selection(cal, study, 0.1);
    QVERIFY(!strict.any);
    QCOMPARE(strict.num_accepted, int64_t(0));
    QCOMPARE(strict.realized_fdr, 0.0);
  }

  void fixedThresholdIsTheLoosestPassing() {
    // 1,000 calibration queries: the 500 most certain all correct, the rest
    // all wrong. Thresholds up to the 500th pass (0 wrong in up to 500: the
    // bound 1 - (delta/G)^(1/500) ~ 0.016 at G = 50, delta 0.1); the next
    // quantile adds 20 wrong in 520 (bound above 0.05).
    ScoredQueries cal;
    for (int i = 0; i < 1000; ++i) {
      cal.score.push_back(i);
      cal.correct.push_back(i < 500 ? 1 : 0);
    }
    ScoredQueries study{{100, 499, 500, 900}, {1, 1, 0, 0}};
    const AcceptResult r = fixed_threshold(cal, study, 0.05, 0.1, 50);
    QVERIFY(r.any);
    QCOMPARE(r.threshold, 499.0);
    QCOMPARE(r.calibration_accepted, int64_t(500));
    QCOMPARE(r.calibration_wrong, int64_t(0));
    QCOMPARE(r.accepted, (std::vector<char>{1, 1, 0, 0}));
    QCOMPARE(r.power, 1.0);
    // Too few calibration queries to bound anything below alpha: none passes.
    ScoredQueries few{{1, 2, 3}, {1, 1, 1}};
    const AcceptResult none = fixed_threshold(few, study, 0.05, 0.1, 50);
    QVERIFY(!none.any);
    QCOMPARE(none.num_accepted, int64_t(0));
  }

  // The guarantees, empirically: 1,500 calibration and 1,500 study queries,
  // 300 random draws, alpha = delta = 0.1. Conformal selection controls the
  // expected FDR: its mean stays at or below alpha (within three standard
  // errors of the mean); the fixed threshold bounds the FDR with
  // probability 1 - delta: its mean is well below alpha and it exceeds
  // alpha (by more than the study set's own sampling noise) rarely.
  void theGuaranteesHoldEmpirically() {
    std::mt19937_64 rng(20261222);
    const double alpha = 0.1, delta = 0.1;
    const int reps = 300;
    double sum_c = 0, sum_c2 = 0, sum_f = 0, power_c = 0, power_f = 0;
    int over_f = 0;
    for (int rep = 0; rep < reps; ++rep) {
      const ScoredQueries cal = synthetic(rng, 1500), study = synthetic(rng, 1500);
      const AcceptResult c = conformal_selection(cal, study, alpha);
      const AcceptResult f = fixed_threshold(cal, study, alpha, delta);
      sum_c += c.realized_fdr;
      sum_c2 += c.realized_fdr * c.realized_fdr;
      sum_f += f.realized_fdr;
      power_c += c.power;
      power_f += f.power;
      over_f += f.realized_fdr > alpha + 0.03 ? 1 : 0;
    }
    const double mean_c = sum_c / reps, mean_f = sum_f / reps;
    const double se_c = std::sqrt(std::max(0.0, sum_c2 / reps - mean_c * mean_c) / reps);
    qInfo(
        "conformal: mean FDR %.4f (se %.4f), power %.3f; fixed threshold: mean FDR %.4f, "
        "power %.3f, %d of %d draws above alpha + 0.03",
        mean_c, se_c, power_c / reps, mean_f, power_f / reps, over_f, reps);
    QVERIFY2(mean_c <= alpha + 3 * se_c, qPrintable(QString::number(mean_c)));
    QVERIFY(mean_c > alpha / 2);  // not trivially conservative: it uses the budget
    QVERIFY2(mean_f <= alpha, qPrintable(QString::number(mean_f)));
    QVERIFY(over_f <= int(delta * reps));
    QVERIFY(power_c / reps > 0.2 && power_f / reps > 0.1);
    QVERIFY(power_c > power_f);  // the exact rule accepts more
  }

  void badInputIsRefused() {
    const ScoredQueries ok{{1, 2}, {1, 0}};
    EXPECT_STUN_ERROR(conformal_selection({}, ok, 0.1), "calibration", "empty");
    EXPECT_STUN_ERROR(conformal_selection(ok, {{1, NAN}, {1, 1}}, 0.1), "study query 1",
                      "non-finite");
    EXPECT_STUN_ERROR(conformal_selection(ok, {{1}, {1, 0}}, 0.1), "1 scores", "2 correctness");
    EXPECT_STUN_ERROR(conformal_selection(ok, ok, 0.0), "alpha", "between 0 and 1");
    EXPECT_STUN_ERROR(fixed_threshold(ok, ok, 0.1, 1.0), "delta", "between 0 and 1");
    EXPECT_STUN_ERROR(fixed_threshold(ok, ok, 0.1, 0.1, 0), "grid", "at least one");
  }
};

QTEST_GUILESS_MAIN(AcceptTest)
#include "accept_test.moc"
