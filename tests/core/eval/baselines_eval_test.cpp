// Retrieval by PFE's mutual likelihood score against brute force on random
// data (ties included), its bad-input errors, and Spearman's rank
// correlation against hand-computed cases.

#include <QtTest>

#include <cmath>
#include <random>

#include "core/eval/mls.h"
#include "core/eval/rank_correlation.h"
#include "core/util/error.h"

using namespace stun;

namespace {

MatrixF random_matrix(int64_t r, int64_t c, std::mt19937& rng, float lo, float hi) {
  std::uniform_real_distribution<float> u(lo, hi);
  MatrixF m(r, c);
  for (float& v : m.data) v = u(rng);
  return m;
}

}  // namespace

class BaselinesEvalTest : public QObject {
  Q_OBJECT

 private Q_SLOTS:
  void mlsScoreIsTheFormula() {
    const float mu1[] = {1, 0}, s1[] = {0.5f, 0.25f}, mu2[] = {0, 0}, s2[] = {0.5f, 0.75f};
    // -(1 / 1 + log 1 + 0 / 1 + log 1) = -1
    QCOMPARE(mls_score(mu1, s1, mu2, s2, 2), -1.0);
    const float s3[] = {1.5f, 1.0f};
    // -(1 / 2 + log 2 + log 1.25)
    QVERIFY(std::fabs(mls_score(mu1, s1, mu2, s3, 2) - -(0.5 + std::log(2.0) + std::log(1.25))) <
            1e-7);
  }

  void mlsSearchMatchesBruteForce_data() {
    QTest::addColumn<int>("ndb");
    QTest::addColumn<int>("nq");
    QTest::addColumn<int>("k");
    QTest::addColumn<int>("qblock");
    QTest::addColumn<int>("dbblock");
    QTest::newRow("one block") << 50 << 20 << 10 << 64 << 512;
    QTest::newRow("many blocks") << 333 << 101 << 7 << 8 << 37;
    QTest::newRow("k above ndb") << 5 << 9 << 10 << 4 << 2;
  }

  void mlsSearchMatchesBruteForce() {
    QFETCH(int, ndb);
    QFETCH(int, nq);
    QFETCH(int, k);
    QFETCH(int, qblock);
    QFETCH(int, dbblock);
    std::mt19937 rng(uint32_t(ndb * 31 + nq));
    const int64_t d = 12;
    MatrixF db = random_matrix(ndb, d, rng, -1, 1), q = random_matrix(nq, d, rng, -1, 1);
    const MatrixF dbs = random_matrix(ndb, d, rng, 0.05f, 1),
                  qs = random_matrix(nq, d, rng, 0.05f, 1);
    // Exact duplicates of database row 0 at the end: ties go to the lower index.
    MatrixF db2 = db, dbs2 = dbs;
    for (int64_t c = 0; c < d; ++c) {
      db2(ndb - 1, c) = db2(0, c);
      dbs2(ndb - 1, c) = dbs2(0, c);
    }
    MlsOptions o;
    o.k = k;
    o.query_block = qblock;
    o.db_block = dbblock;
    const Retrieval r = mls_search(db2, dbs2, q, qs, o);
    const int64_t kk = std::min<int64_t>(k, ndb);
    QCOMPARE(r.k(), kk);
    for (int64_t i = 0; i < nq; ++i) {
      std::vector<std::pair<double, int64_t>> all;
      for (int64_t j = 0; j < ndb; ++j)
        all.push_back({-mls_score(q.row(i), qs.row(i), db2.row(j), dbs2.row(j), d), j});
      std::sort(all.begin(), all.end());
      for (int64_t t = 0; t < kk; ++t) {
        QCOMPARE(r.preds(i, t), all[size_t(t)].second);
        QCOMPARE(r.dists(i, t), float(all[size_t(t)].first));
      }
    }
  }

  void mlsSearchRejectsBadInput() {
    MatrixF mu(3, 2, 0.f), s(3, 2, 1.f), bad(3, 1, 1.f), zero(3, 2, 0.f);
    QVERIFY_THROWS_EXCEPTION(StunError, mls_search(mu, bad, mu, s));
    QVERIFY_THROWS_EXCEPTION(StunError, mls_search(mu, zero, mu, s));
    QVERIFY_THROWS_EXCEPTION(StunError, mls_search(mu, s, MatrixF(2, 3, 0.f), MatrixF(2, 3, 1.f)));
  }

  void spearmanByHand() {
    // No ties: x = 1..5, y with ranks 2 1 4 3 5: d^2 = 1+1+1+1+0 = 4,
    // rho = 1 - 6 * 4 / (5 * 24) = 0.8.
    QVERIFY(std::fabs(spearman({1, 2, 3, 4, 5}, {20, 10, 40, 30, 50}) - 0.8) < 1e-12);
    QVERIFY(std::fabs(spearman({1, 2, 3}, {3, 2, 1}) + 1.0) < 1e-12);
    // Ties: ranks of x = 1, 2.5, 2.5, 4; of y = 1, 3, 2, 4; Pearson of the ranks:
    // centred x (-1.5, 0, 0, 1.5), y (-1.5, 0.5, -0.5, 1.5): 4.5 / sqrt(4.5 * 5).
    QVERIFY(std::fabs(spearman({1, 2, 2, 3}, {1, 3, 2, 4}) - 4.5 / std::sqrt(4.5 * 5.0)) < 1e-12);
    QCOMPARE(average_ranks({3, 1, 3, 2}), (std::vector<double>{3.5, 1, 3.5, 2}));
    QVERIFY(std::isnan(spearman({1, 1, 1}, {1, 2, 3})));
    QVERIFY_THROWS_EXCEPTION(StunError, spearman({1, 2}, {1, 2, 3}));
  }
};

QTEST_APPLESS_MAIN(BaselinesEvalTest)
#include "baselines_eval_test.moc"
