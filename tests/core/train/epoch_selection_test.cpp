// The student's epoch selection: the lowest validation ECE among the epochs
// within the tolerance of the best recall@1, with the candidates it keeps
// so that a later rise in recall can still be answered exactly.

#include <QtTest>

#include <cmath>

#include "core/train/epoch_selection.h"
#include "core/util/error.h"

using namespace stun;

class EpochSelectionTest : public QObject {
  Q_OBJECT

  static std::vector<int> epochs_of(const EpochSelector& s) {
    std::vector<int> out;
    for (const EpochScore& c : s.candidates()) out.push_back(c.epoch);
    return out;
  }

 private Q_SLOTS:
  // ECE first falls and then rises while recall has converged: the minimum.
  void lowestEceOnceRecallConverged() {
    EpochSelector s;
    const double recall[] = {0.50, 0.51, 0.512, 0.511, 0.512, 0.513};
    const double ece[] = {0.40, 0.30, 0.22, 0.25, 0.31, 0.35};
    for (int e = 0; e < 6; ++e) s.add({e, recall[e], ece[e]});
    QCOMPARE(s.best(), 2);
  }

  // A half-trained student with a low ECE is not chosen.
  void halfTrainedEpochIsNotChosen() {
    EpochSelector s;
    s.add({0, 0.20, 0.10});
    QCOMPARE(s.best(), 0);  // the only epoch so far
    s.add({1, 0.50, 0.30});
    QCOMPARE(s.best(), 1);
    s.add({2, 0.505, 0.25});
    s.add({3, 0.51, 0.28});
    QCOMPARE(s.best(), 2);
    for (int e : epochs_of(s)) QVERIFY(e != 0);
  }

  // The best falls out of the band when recall rises; an older candidate,
  // not the new epoch, becomes best, and the decision says so.
  void olderCandidateTakesOver() {
    EpochSelector s;
    auto d = s.add({0, 0.500, 0.20});
    QVERIFY(d.keep && d.best_changed && d.best == 0);
    d = s.add({1, 0.505, 0.26});  // neither dominates: both kept, 0 stays best
    QVERIFY(d.keep && !d.best_changed && d.best == 0);
    QCOMPARE(epochs_of(s), (std::vector<int>{0, 1}));
    d = s.add({2, 0.512, 0.30});  // band floor 0.502: epoch 0 is out
    QVERIFY(d.keep);
    QVERIFY(d.best_changed);
    QCOMPARE(d.best, 1);
    QCOMPARE(d.dropped, (std::vector<int>{0}));
    QCOMPARE(epochs_of(s), (std::vector<int>{1, 2}));
  }

  // A dominated epoch (lower recall and higher ECE than a candidate) is
  // not kept at all.
  void dominatedEpochIsNotKept() {
    EpochSelector s;
    s.add({0, 0.50, 0.20});
    const auto d = s.add({1, 0.495, 0.25});
    QVERIFY(!d.keep);
    QVERIFY(!d.best_changed);
    QCOMPARE(epochs_of(s), (std::vector<int>{0}));
  }

  void nanEceNeverWins() {
    EpochSelector s;
    s.add({0, 0.50, std::nan("")});
    QCOMPARE(s.best(), 0);
    s.add({1, 0.50, 0.40});
    QCOMPARE(s.best(), 1);
    QCOMPARE(epochs_of(s), (std::vector<int>{1}));
  }

  void recallRule() {
    EpochSelector s("recall");
    s.add({0, 0.30, 0.1});
    auto d = s.add({1, 0.40, 0.5});
    QVERIFY(d.best_changed && d.keep && d.best == 1);
    QCOMPARE(d.dropped, (std::vector<int>{0}));
    d = s.add({2, 0.40, 0.2});  // a tie keeps the earlier epoch
    QVERIFY(!d.keep && !d.best_changed && d.best == 1);
  }

  void zeroToleranceIsTheBestRecallsLowestEce() {
    EpochSelector s("ece", 0.0);
    s.add({0, 0.50, 0.10});
    s.add({1, 0.52, 0.40});
    s.add({2, 0.52, 0.30});
    QCOMPARE(s.best(), 2);
  }

  void roundTripsThroughJson() {
    EpochSelector s;
    s.add({0, 0.500, 0.20});
    s.add({1, 0.505, std::nan("")});
    s.add({2, 0.506, 0.26});
    const nlohmann::json j = nlohmann::json::parse(s.to_json().dump());
    EpochSelector r = EpochSelector::from_json(j, "test");
    QCOMPARE(r.best(), s.best());
    QCOMPARE(epochs_of(r), epochs_of(s));
    // Both go on to the same decision.
    const auto a = s.add({3, 0.53, 0.3}), b = r.add({3, 0.53, 0.3});
    QCOMPARE(a.best, b.best);
    QCOMPARE(a.dropped, b.dropped);
  }

  void rejectsBadRulesAndRecords() {
    QVERIFY_THROWS_EXCEPTION(StunError, EpochSelector("loss"));
    QVERIFY_THROWS_EXCEPTION(StunError, EpochSelector("ece", -0.1));
    QVERIFY_THROWS_EXCEPTION(StunError, EpochSelector::from_json({{"rule", "ece"}}, "x"));
  }
};

QTEST_GUILESS_MAIN(EpochSelectionTest)
#include "epoch_selection_test.moc"
