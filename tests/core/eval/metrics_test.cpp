// Hand-computed cases for every metric of docs/metrics.md. Each expected value
// is worked out in the comment beside it.

#include <QtTest>

#include <algorithm>

#include <cmath>

#include "core/eval/binning.h"
#include "core/eval/calibration.h"
#include "core/eval/cleaning.h"
#include "core/eval/evaluation.h"
#include "core/eval/recognition.h"
#include "core/eval/uncertainty.h"
#include "core/util/error.h"

using namespace stun;

namespace {

// Builds a Retrieval from rows of predictions (dists default to the rank).
Retrieval retrieval(const std::vector<std::vector<int64_t>>& preds,
                    const std::vector<std::vector<float>>& dists = {}) {
  Retrieval r;
  const int64_t k = int64_t(preds.front().size());
  r.preds = MatrixI64(int64_t(preds.size()), k);
  r.dists = MatrixF(int64_t(preds.size()), k);
  for (size_t q = 0; q < preds.size(); ++q) {
    for (int64_t i = 0; i < k; ++i) {
      r.preds(int64_t(q), i) = preds[q][size_t(i)];
      r.dists(int64_t(q), i) = dists.empty() ? float(i + 1) : dists[q][size_t(i)];
    }
  }
  return r;
}

Positives positives(const std::vector<std::vector<int64_t>>& rows) {
  Positives p;
  for (const auto& row : rows) {
    p.indices.insert(p.indices.end(), row.begin(), row.end());
    p.offsets.push_back(int64_t(p.indices.size()));
  }
  return p;
}

// Top-1 retrieval whose correctness and distance are given per query:
// query q predicts db index q when correct (its positive), else db index 1000.
void top1_case(const std::vector<float>& d1, const std::vector<int>& correct, Retrieval& r,
               Positives& p) {
  std::vector<std::vector<int64_t>> preds, pos;
  std::vector<std::vector<float>> dists;
  for (size_t q = 0; q < d1.size(); ++q) {
    preds.push_back({correct[q] ? int64_t(q) : 1000});
    dists.push_back({d1[q]});
    pos.push_back({int64_t(q)});
  }
  r = retrieval(preds, dists);
  p = positives(pos);
}

MatrixF column(const std::vector<double>& u) {
  MatrixF m(int64_t(u.size()), 1);
  for (size_t i = 0; i < u.size(); ++i) m(int64_t(i), 0) = float(u[i]);
  return m;
}

}  // namespace

class MetricsTest : public QObject {
  Q_OBJECT
 private slots:
  // recall@n and mAP@n over six queries, one culled, one with a repeated
  // prediction, one whose positives outnumber K.
  void recallAndMap() {
    const Retrieval r =
        retrieval({{5, 2, 7}, {1, 3, 4}, {0, 6, 8}, {0, 1, 2}, {3, 3, 4}, {10, 11, 12}});
    const Positives p = positives({{2, 7}, {1}, {9}, {}, {3, 4}, {11, 13, 14, 15, 16}});
    const auto qs = evaluated_queries(p);
    QCOMPARE(qs, (std::vector<int64_t>{0, 1, 2, 4, 5}));  // query 3 culled
    // top-1 hits: q1, q4 -> 2/5; within 3: q0, q1, q4, q5 -> 4/5
    QCOMPARE(recall_at(r, p, qs, 1), 0.4);
    QCOMPARE(recall_at(r, p, qs, 3), 0.8);
    // AP@3: q0 (1/2)(1/2 + 2/3) = 7/12; q1 1; q2 0; q4 (1/2)(1 + 2/3) = 5/6
    // (the repeated 3 at rank 2 is not a second hit); q5 (1/3)(1/2) = 1/6
    QVERIFY(qAbs(average_precision_at(r, p, 0, 3) - 7.0 / 12) < 1e-12);
    QVERIFY(qAbs(average_precision_at(r, p, 4, 3) - 5.0 / 6) < 1e-12);
    QVERIFY(qAbs(average_precision_at(r, p, 5, 3) - 1.0 / 6) < 1e-12);
    QVERIFY(qAbs(map_at(r, p, qs, 3) - (7.0 / 12 + 1 + 0 + 5.0 / 6 + 1.0 / 6) / 5) < 1e-12);
    QCOMPARE(map_at(r, p, qs, 1), recall_at(r, p, qs, 1));
    // K smaller than the positives set: all three predictions positive gives 1.
    const Retrieval full = retrieval({{13, 14, 15}});
    const Positives many = positives({{11, 13, 14, 15, 16}});
    QCOMPARE(map_at(full, many, {0}, 3), 1.0);
    // n larger than K is a clear error.
    QVERIFY_THROWS_EXCEPTION(StunError, recall_at(r, p, qs, 5));
  }

  void thresholdAp_data() {
    QTest::addColumn<std::vector<float>>("d1");
    QTest::addColumn<std::vector<int>>("correct");
    QTest::addColumn<double>("ap");
    QTest::addColumn<double>("ranked");
    // Accepted sets as t rises: {c} R=.5 P=1; {c,w} R=.5 P=.5; {c,w,c} R=1 P=2/3
    // (0.5 itself is never accepted: d1 < t strictly). Only the step from
    // R=.5 to R=1 adds area, at the preceding precision .5: AP = .25.
    // Ranked AP: order c, w, c, w -> precisions 1 and 2/3 -> 5/6.
    QTest::newRow("mixed") << std::vector<float>{0.1f, 0.2f, 0.3f, 0.5f}
                           << std::vector<int>{1, 0, 1, 0} << 0.25 << 5.0 / 6;
    // All correct: R climbs 1/3 -> 2/3 at P = 1 and never reaches 1 (the max
    // d1 is not accepted): AP = 1/3. Ranked AP = 1.
    QTest::newRow("all-correct") << std::vector<float>{0.1f, 0.2f, 0.3f}
                                 << std::vector<int>{1, 1, 1} << 1.0 / 3 << 1.0;
    // All wrong: TP + FN = 0 at every threshold, all skipped: AP = 0.
    QTest::newRow("all-wrong") << std::vector<float>{0.1f, 0.2f, 0.3f} << std::vector<int>{0, 0, 0}
                               << 0.0 << 0.0;
    // One query: min = max, nothing is ever accepted: AP = 0.
    QTest::newRow("one-query") << std::vector<float>{0.4f} << std::vector<int>{1} << 0.0 << 1.0;
    // Ties in distance: equal d1 enter together; t in (0.2, 0.3]: {c, w}
    // R=.5 P=.5, then {c,w,c} R=1 P=2/3; AP = .5 * .5 = .25. Ranked AP with
    // ties kept in query order: c, w, c -> (1 + 2/3)/2 = 5/6.
    QTest::newRow("ties") << std::vector<float>{0.2f, 0.2f, 0.3f, 0.4f}
                          << std::vector<int>{1, 0, 1, 0} << 0.25 << 5.0 / 6;
  }
  void thresholdAp() {
    QFETCH(std::vector<float>, d1);
    QFETCH(std::vector<int>, correct);
    QFETCH(double, ap);
    QFETCH(double, ranked);
    Retrieval r;
    Positives p;
    top1_case(d1, correct, r, p);
    const auto qs = evaluated_queries(p);
    const PrCurve pr = threshold_pr(r, p, qs);
    QVERIFY2(qAbs(pr.ap - ap) < 1e-12, qPrintable(QString::number(pr.ap, 'g', 17)));
    QVERIFY(qAbs(ranked_ap(r, p, qs) - ranked) < 1e-12);
    QCOMPARE(pr.recall.size(), pr.precision.size());
    for (size_t i = 1; i < pr.thresholds.size(); ++i)
      QVERIFY(pr.thresholds[i] > pr.thresholds[i - 1]);
  }

  void reductions() {
    MatrixF s(1, 4);
    s(0, 0) = 1, s(0, 1) = 4, s(0, 2) = 16, s(0, 3) = 64;
    QCOMPARE(scalar_uncertainty(s)[0], 85.0 / 4);
    QCOMPARE(scalar_uncertainty(s, Reduction::MeanSigma)[0], (1 + 2 + 4 + 8) / 4.0);
    QVERIFY(qAbs(scalar_uncertainty(s, Reduction::MeanLogSigmaSq)[0] - std::log(4096.0) / 4 * 1.0) <
            1e-12 * 10 + std::fabs(std::log(1.0 * 4 * 16 * 64) / 4 - std::log(4096.0) / 4));
    QVERIFY(qAbs(scalar_uncertainty(s, Reduction::HarmonicMean)[0] -
                 4.0 / (1 + 0.25 + 0.0625 + 1.0 / 64)) < 1e-12);
    QCOMPARE(parse_reduction("harmonic-mean"), Reduction::HarmonicMean);
    QVERIFY_THROWS_EXCEPTION(StunError, parse_reduction("median"));
  }

  // ln(p90/p10) with nearest-rank percentiles; scale-free; the edge cases.
  void uncertaintySpread() {
    std::vector<double> u;
    for (int i = 1; i <= 10; ++i) u.push_back(double(i));  // p10 = 1, p90 = 9
    QCOMPARE(uncertainty_spread(u), std::log(9.0));
    for (double& v : u) v *= 1e-3;
    QVERIFY(qAbs(uncertainty_spread(u) - std::log(9.0)) < 1e-12);
    std::reverse(u.begin(), u.end());  // order does not matter
    QVERIFY(qAbs(uncertainty_spread(u) - std::log(9.0)) < 1e-12);
    // The demo's collapsed student: sigma^2 within 1.0000..1.0012.
    std::vector<double> flat;
    for (int i = 0; i <= 100; ++i) flat.push_back(1.0 + 0.0012 * i / 100);
    QVERIFY(uncertainty_spread(flat) < kCollapsedSpread);
    QCOMPARE(uncertainty_spread({2.0}), 0.0);
    QCOMPARE(uncertainty_spread({}), 0.0);
    QVERIFY(std::isinf(uncertainty_spread({0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 1})));
  }

  // N < 1000: floor(0.001 N) = 0 and the max always sits in the closed last
  // bin, so the zoom stops at k = 0.
  void zoomedBinsNoZoom() {
    const std::vector<double> u{0, 1, 2, 3, 4, 5, 6, 7, 8, 10};
    std::vector<int64_t> qs(10);
    std::iota(qs.begin(), qs.end(), 0);
    const Bins b = zoomed_bins(u, qs, 3);  // edges 0, 5, 10
    QCOMPARE(b.zoom_k, 0);
    QCOMPARE(b.left_out, int64_t(0));
    QCOMPARE(b.edges, (std::vector<double>{0, 5, 10}));
    QCOMPARE(b.counts(), (std::vector<int64_t>{5, 5}));
    QCOMPARE(b.confidence, (std::vector<double>{1.0, 0.5}));
    QCOMPARE(b.members[1], (std::vector<int64_t>{5, 6, 7, 8, 9}));
  }

  // N = 1000, floor(0.001 N) = 1: 997 queries at 0.05, two at 4.8, the max at
  // 10. Parent edges 0.05 + 0.995 i; k = 0 last bin [9.005, 10] holds 1 (not
  // > 1); k = 1..4 last bins [8.11, 9.005], [7.214, 8.01], [6.319, 7.015],
  // [5.423, 6.02] are empty; k = 5 edges run to parent[5] = 5.025 and the last
  // bin [4.5275, 5.025] holds both 4.8s: stop. The max is left out.
  void zoomedBinsZoomStopsMidway() {
    std::vector<double> u(997, 0.05);
    u.push_back(4.8), u.push_back(4.8), u.push_back(10.0);
    std::vector<int64_t> qs(1000);
    std::iota(qs.begin(), qs.end(), 0);
    const Bins b = zoomed_bins(u, qs, 11);
    QCOMPARE(b.zoom_k, 5);
    QCOMPARE(b.left_out, int64_t(1));
    QVERIFY(qAbs(b.edges.back() - 5.025) < 1e-12);
    QCOMPARE(b.counts(), (std::vector<int64_t>{997, 0, 0, 0, 0, 0, 0, 0, 0, 2}));
  }

  // The zoom loop hits its last step k = M - 2 = 9: edges run from 0.05 to
  // parent[1] = 0.05 + 0.995 = 1.045 in steps of 0.0995, so the groups at
  // .05 .15 .25 .35 .45 fill bins 0..4; the two large values (5, 10) are left
  // out; bins 5..9 stay empty.
  void zoomedBinsLastStep() {
    std::vector<double> u;
    const int counts[5] = {200, 200, 200, 200, 198};
    for (int g = 0; g < 5; ++g) u.insert(u.end(), size_t(counts[g]), 0.05 + 0.1 * g);
    u.push_back(5.0), u.push_back(10.0);
    std::vector<int64_t> qs(u.size());
    std::iota(qs.begin(), qs.end(), 0);
    const Bins b = zoomed_bins(u, qs, 11);
    QCOMPARE(b.zoom_k, 9);
    QCOMPARE(b.left_out, int64_t(2));
    QVERIFY(qAbs(b.edges.back() - 1.045) < 1e-12);
    QCOMPARE(b.counts(), (std::vector<int64_t>{200, 200, 200, 200, 198, 0, 0, 0, 0, 0}));
  }

  void equalMassBins() {
    const std::vector<double> u{0.9, 0.1, 0.5, 0.5, 0.3, 0.7};
    const Bins b = equal_mass_bins(u, {0, 1, 2, 3, 4, 5}, 4);  // 3 bins of 2
    // rank order (ties by index): 1(0.1) 4(0.3) 2(0.5) 3(0.5) 5(0.7) 0(0.9)
    QCOMPARE(b.members[0], (std::vector<int64_t>{1, 4}));
    QCOMPARE(b.members[1], (std::vector<int64_t>{2, 3}));
    QCOMPARE(b.members[2], (std::vector<int64_t>{0, 5}));
    QCOMPARE(b.edges, (std::vector<double>{0.1, 0.5, 0.7, 0.9}));
  }

  // Two bins of five: bin 0 (target 1.0) has 4/5 correct, bin 1 (target 0.5)
  // has 2/5: ECE = .5 * .2 + .5 * .1 = .15, MCE = .2.
  void eceTwoBins() {
    const std::vector<double> u{0, 1, 2, 3, 4, 5, 6, 7, 8, 10};
    Retrieval r;
    Positives p;
    top1_case(std::vector<float>(10, 1.0f), {1, 1, 1, 1, 0, 1, 0, 1, 0, 0}, r, p);
    std::vector<int64_t> qs(10);
    std::iota(qs.begin(), qs.end(), 0);
    const Bins b = zoomed_bins(u, qs, 3);
    const Calibration c = calibrate({MetricSpec::Kind::Recall, 1}, b, r, p, 10);
    QCOMPARE(c.per_bin, (std::vector<double>{0.8, 0.4}));
    QVERIFY(qAbs(c.ece - 0.15) < 1e-12);
    QVERIFY(qAbs(c.mce - 0.2) < 1e-12);
  }

  // Edges 0, 3, 6, 9: the middle bin is empty and skipped. Bin 0: 3/3 correct
  // against 1.0; bin 2: 1/2 against 1/3: ECE = 2/5 * 1/6 = 1/15.
  void eceEmptyBin() {
    const std::vector<double> u{0, 0, 0, 9, 9};
    Retrieval r;
    Positives p;
    top1_case(std::vector<float>(5, 1.0f), {1, 1, 1, 1, 0}, r, p);
    const Bins b = zoomed_bins(u, {0, 1, 2, 3, 4}, 4);
    QCOMPARE(b.counts(), (std::vector<int64_t>{3, 0, 2}));
    const Calibration c = calibrate({MetricSpec::Kind::Recall, 1}, b, r, p, 5);
    QVERIFY(std::isnan(c.per_bin[1]));
    QVERIFY(qAbs(c.ece - 1.0 / 15) < 1e-12);
    QVERIFY(qAbs(c.mce - 1.0 / 6) < 1e-12);
    // Value-based targets: bin 0 mean of 1 - 0/9 = 1, bin 2 mean of 1 - 9/9 = 0.
    const std::vector<int64_t> qs{0, 1, 2, 3, 4};
    const Calibration v =
        calibrate({MetricSpec::Kind::Recall, 1}, b, r, p, 5, ConfidenceKind::Value, &u, &qs);
    QCOMPARE(v.target[0], 1.0);
    QCOMPARE(v.target[2], 0.0);
    QVERIFY(qAbs(v.ece - 2.0 / 5 * 0.5) < 1e-12);
  }

  // A bin of one query has AP = 0 (its own thresholds have min = max).
  void apOfSingleQueryBin() {
    const std::vector<double> u{0, 0, 0, 9};
    Retrieval r;
    Positives p;
    top1_case({0.1f, 0.2f, 0.3f, 0.4f}, {1, 0, 1, 1}, r, p);
    const Bins b = zoomed_bins(u, {0, 1, 2, 3}, 3);
    QCOMPARE(b.counts(), (std::vector<int64_t>{3, 1}));
    const Calibration c = calibrate({MetricSpec::Kind::Ap, 0}, b, r, p, 4);
    QCOMPARE(c.per_bin[1], 0.0);
    // Bin 0 is the "mixed"-like case c, w, c with d1 .1 .2 .3: {c} R=.5 P=1,
    // {c,w} R=.5 P=.5; .3 never accepted: AP = 0 (R never moves).
    QCOMPARE(c.per_bin[0], 0.0);
  }

  // Five queries, u = .5 .1 .9 .3 .7, correct = 0 1 1 1 0. Most uncertain
  // first: q2(c) q4(w) q0(w) q3(c) q1(c). floor(f*5) removed = 0 0 1 1 2 2 3 3 4 4.
  void cleaning() {
    const std::vector<double> u{0.5, 0.1, 0.9, 0.3, 0.7};
    const std::vector<char> correct{0, 1, 1, 1, 0};
    const CleaningCurve c = query_cleaning(u, correct, {0, 1, 2, 3, 4});
    const std::vector<double> expect{0.6, 0.6, 0.5, 0.5, 2.0 / 3, 2.0 / 3, 1, 1, 1, 1};
    const std::vector<double> oracle{0.6, 0.6, 0.75, 0.75, 1, 1, 1, 1, 1, 1};
    QCOMPARE(c.fractions.size(), size_t(10));
    for (size_t i = 0; i < 10; ++i) {
      QVERIFY(qAbs(c.recall1[i] - expect[i]) < 1e-12);
      QVERIFY(qAbs(c.oracle[i] - oracle[i]) < 1e-12);
      QVERIFY(qAbs(c.fractions[i] - i / 10.0) < 1e-12);
    }
    QVERIFY(qAbs(c.improvement - 0.4) < 1e-12);
    // Trapezoids with step .1: 0.1 * (sum - (first + last) / 2).
    const double ausc = 0.1 * ((0.6 + 0.6 + 0.5 + 0.5 + 4.0 / 3 + 4) - 0.8);
    const double oracle_area = 0.1 * (8.7 - 0.8);
    QVERIFY(qAbs(c.ausc - ausc) < 1e-12);
    QVERIFY(qAbs(c.ause - (oracle_area - ausc)) < 1e-12);
  }

  // Ds = 0: recognition metrics only; Ds = 1: calibration from one variance.
  void evaluateMethodDs0AndDs1() {
    Retrieval r;
    Positives p;
    top1_case({0.1f, 0.2f, 0.3f, 0.5f}, {1, 0, 1, 0}, r, p);
    EvalOptions opt;
    opt.n_values = {1};
    const MethodEvaluation e0 = evaluate_method(r, p, nullptr, opt);
    QVERIFY(!e0.has_uncertainty);
    QCOMPARE(e0.recall.at(1), 0.5);
    QVERIFY(qAbs(e0.pr.ap - 0.25) < 1e-12);
    QVERIFY(e0.calibration.metrics.empty());
    MatrixF empty(4, 0);
    QVERIFY(!evaluate_method(r, p, &empty, opt).has_uncertainty);

    const MatrixF s = column({0.1, 0.9, 0.2, 0.8});
    opt.num_edges = 3;  // edges .1 .5 .9: bin 0 {q0, q2} both correct, bin 1 {q1, q3} wrong
    const MethodEvaluation e1 = evaluate_method(r, p, &s, opt);
    QVERIFY(e1.has_uncertainty);
    const Calibration* c = e1.calibration.find({MetricSpec::Kind::Recall, 1});
    QVERIFY(c);
    QCOMPARE(c->per_bin, (std::vector<double>{1.0, 0.0}));
    QVERIFY(qAbs(c->ece - 0.25) < 1e-6);                 // .5 * 0 + .5 * |0 - .5|
    QCOMPARE(e1.calibration.metrics.size(), size_t(3));  // recall@1, map@1, ap
    QVERIFY(qAbs(e1.cleaning.improvement - 0.5) < 1e-12);
  }

  void culledAndCounted() {
    Retrieval r = retrieval({{0}, {1}, {2}});
    Positives p = positives({{0}, {}, {5}});
    EvalOptions opt;
    opt.n_values = {1};
    const MethodEvaluation e = evaluate_method(r, p, nullptr, opt);
    QCOMPARE(e.num_queries, int64_t(3));
    QCOMPARE(e.num_evaluated, int64_t(2));
    QCOMPARE(e.num_culled, int64_t(1));
    QCOMPARE(e.recall.at(1), 0.5);
    Positives none = positives({{}, {}, {}});
    QVERIFY_THROWS_EXCEPTION(StunError, evaluate_method(r, none, nullptr, opt));
  }

  void metricNames() {
    QCOMPARE(MetricSpec::parse("r@5").name(), std::string("recall@5"));
    QCOMPARE(MetricSpec::parse("mAP@10").name(), std::string("map@10"));
    QCOMPARE(MetricSpec::parse("AP").short_name(), std::string("AP"));
    QVERIFY_THROWS_EXCEPTION(StunError, MetricSpec::parse("r@x"));
    QCOMPARE(standard_metrics({1, 5, 10}).size(), size_t(7));
  }
};

QTEST_APPLESS_MAIN(MetricsTest)
#include "metrics_test.moc"
