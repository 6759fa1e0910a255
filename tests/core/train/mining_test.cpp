// Tuple mining on a hand-made split: the positive is the nearest non-trivial
// positive in embedding space, negatives come only from beyond posDistThr and
// must violate the margin, queries without one are skipped and counted, and
// remembered negatives carry over between epochs.

#include <QtTest>

#include "core/train/mining.h"
#include "core/util/error.h"

using namespace stun;

namespace {

// Query 0 at the origin: db0 (3 m) and db1 (8 m) are non-trivial positives,
// db5 (15 m) is neither positive nor negative, db2, db3, db4, db6 lie beyond
// 25 m. Query 1 has nothing within 10 m. Query 2 has db6 at 5 m.
PlaceDataset split() {
  PlaceDataset d;
  d.split = "train";
  const double db[7][2] = {{3, 0}, {8, 0}, {30, 0}, {0, 40}, {-50, 0}, {15, 0}, {0, 205}};
  const double q[3][2] = {{0, 0}, {1000, 1000}, {0, 200}};
  d.utm_db = MatrixD(7, 2);
  d.utm_q = MatrixD(3, 2);
  for (int i = 0; i < 7; ++i) d.utm_db(i, 0) = db[i][0], d.utm_db(i, 1) = db[i][1];
  for (int i = 0; i < 3; ++i) d.utm_q(i, 0) = q[i][0], d.utm_q(i, 1) = q[i][1];
  d.db_images.assign(7, "");
  d.q_images.assign(3, "");
  return d;
}

// Embeddings: q0 (0,0); db1 at 0.5 is the nearer positive (db0 at 1); db3
// (0.283) and db2 (0.7) violate 0.5 + sqrt(0.1) = 0.816, db4 (3) does not;
// db5 (0.1) is nearest of all but not a potential negative. q2 sits at
// (10, 10) next to its positive db6 with every negative far away.
void embeddings(MatrixF& db, MatrixF& q) {
  const float e_db[7][2] = {{1, 0}, {0.5f, 0}, {0.7f, 0},  {0.2f, 0.2f},
                            {3, 0}, {0.1f, 0}, {10, 10.1f}};
  const float e_q[3][2] = {{0, 0}, {5, 5}, {10, 10}};
  db = MatrixF(7, 2);
  q = MatrixF(3, 2);
  for (int i = 0; i < 7; ++i) db(i, 0) = e_db[i][0], db(i, 1) = e_db[i][1];
  for (int i = 0; i < 3; ++i) q(i, 0) = e_q[i][0], q(i, 1) = e_q[i][1];
}

}  // namespace

class MiningTest : public QObject {
  Q_OBJECT
 private slots:
  void picksViolatingNegativesAndSkips() {
    MatrixF db, q;
    embeddings(db, q);
    TupleMiner miner(split(), MiningConfig{});
    QCOMPARE(miner.training_queries(), (std::vector<int64_t>{0, 2}));
    const MinedEpoch e = miner.mine(db, q, 0);
    QCOMPARE(e.training_queries, int64_t(2));
    QCOMPARE(e.skipped, int64_t(1));  // query 2: no violating negative
    QCOMPARE(e.tuples.size(), size_t(1));
    QCOMPARE(e.tuples[0].query, int64_t(0));
    QCOMPARE(e.tuples[0].positive, int64_t(1));
    QCOMPARE(e.tuples[0].negatives, (std::vector<int64_t>{3, 2}));
    QCOMPARE(miner.remembered()[0], (std::vector<int64_t>{3, 2}));
  }

  void capsAndContrastive() {
    MatrixF db, q;
    embeddings(db, q);
    MiningConfig one;
    one.negatives_per_tuple = 1;
    TupleMiner a(split(), one);
    QCOMPARE(a.mine(db, q, 0).tuples[0].negatives, (std::vector<int64_t>{3}));
    // Contrastive: d_neg < sqrt(0.4) = 0.632 keeps db3 (0.283) only.
    MiningConfig c;
    c.contrastive = true;
    c.margin = 0.4;
    TupleMiner b(split(), c);
    QCOMPARE(b.mine(db, q, 0).tuples[0].negatives, (std::vector<int64_t>{3}));
  }

  void rememberedNegativesCarryOver() {
    MatrixF db, q;
    embeddings(db, q);
    MiningConfig none;
    none.random_negatives = 0;  // only remembered negatives are candidates
    TupleMiner miner(split(), none);
    QCOMPARE(miner.mine(db, q, 0).tuples.size(), size_t(0));
    miner.set_remembered({{3, 2}, {}, {}});
    const MinedEpoch e = miner.mine(db, q, 1);
    QCOMPARE(e.tuples.size(), size_t(1));
    QCOMPARE(e.tuples[0].negatives, (std::vector<int64_t>{3, 2}));
    QVERIFY_THROWS_EXCEPTION(StunError, miner.set_remembered({{99}, {}, {}}));
  }

  void deterministicPerEpoch() {
    // A larger random split: the same (seed, epoch) mines the same tuples.
    PlaceDataset d;
    d.utm_db = MatrixD(300, 2);
    d.utm_q = MatrixD(60, 2);
    MatrixF db(300, 8), q(60, 8);
    for (int i = 0; i < 300; ++i) {
      d.utm_db(i, 0) = 5.0 * i, d.utm_db(i, 1) = 0;
      for (int j = 0; j < 8; ++j) db(i, j) = float(std::sin(i * 1.3 + j));
    }
    for (int i = 0; i < 60; ++i) {
      d.utm_q(i, 0) = 25.0 * i + 1, d.utm_q(i, 1) = 0;
      for (int j = 0; j < 8; ++j) q(i, j) = float(std::sin(i * 6.5 + j + 0.2));
    }
    d.db_images.assign(300, "");
    d.q_images.assign(60, "");
    MiningConfig cfg;
    cfg.random_negatives = 50;
    cfg.nearest_negatives = 20;
    cfg.margin = 2.0;
    TupleMiner a(d, cfg), b(d, cfg);
    const MinedEpoch ea = a.mine(db, q, 4), eb = b.mine(db, q, 4);
    QCOMPARE(ea.tuples.size(), eb.tuples.size());
    QVERIFY(!ea.tuples.empty());
    for (size_t i = 0; i < ea.tuples.size(); ++i) {
      QCOMPARE(ea.tuples[i].negatives, eb.tuples[i].negatives);
      // Negatives are never within posDistThr of the query.
      for (int64_t n : ea.tuples[i].negatives) {
        QVERIFY(std::fabs(d.utm_db(n, 0) - d.utm_q(ea.tuples[i].query, 0)) > 25.0);
      }
      QVERIFY(int64_t(ea.tuples[i].negatives.size()) <= cfg.negatives_per_tuple);
    }
  }

  void splitWithoutPositivesIsAnError() {
    PlaceDataset d = split();
    for (int i = 0; i < 3; ++i) d.utm_q(i, 0) += 5000;
    QVERIFY_THROWS_EXCEPTION(StunError, TupleMiner(d, MiningConfig{}));
  }
};

QTEST_APPLESS_MAIN(MiningTest)
#include "mining_test.moc"
