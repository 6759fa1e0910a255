// Exact kNN: hand-made geometry, ties by lower index, blocking that does not
// change results, and clear errors.

#include <QtTest>

#include <random>

#include "core/eval/knn.h"
#include "core/eval/mls.h"
#include "core/eval/positives.h"
#include "core/eval/ranking_stream.h"
#include "core/util/error.h"

using namespace stun;

namespace {

MatrixF rows(const std::vector<std::vector<float>>& v) {
  MatrixF m(int64_t(v.size()), int64_t(v.front().size()));
  for (size_t r = 0; r < v.size(); ++r)
    for (size_t c = 0; c < v[r].size(); ++c) m(int64_t(r), int64_t(c)) = v[r][c];
  return m;
}

MatrixF row_block(const MatrixF& m, int64_t r0, int64_t r1) {
  MatrixF b(r1 - r0, m.cols);
  std::copy(m.row(r0), m.row(r0) + (r1 - r0) * m.cols, b.data.begin());
  return b;
}

MatrixD utm(const std::vector<std::pair<double, double>>& v) {
  MatrixD m(int64_t(v.size()), 2);
  for (size_t i = 0; i < v.size(); ++i)
    m(int64_t(i), 0) = v[i].first, m(int64_t(i), 1) = v[i].second;
  return m;
}

}  // namespace

class KnnTest : public QObject {
  Q_OBJECT
 private slots:
  void handMadeGeometry() {
    // db: (0,0) (1,0) (0,2) (3,3); query (0.9, 0.1): squared distances
    // .82, .02, 4.42 (.81 + 3.61), 13.45 (4.41 + 8.41).
    const MatrixF db = rows({{0, 0}, {1, 0}, {0, 2}, {3, 3}});
    const MatrixF q = rows({{0.9f, 0.1f}});
    KnnOptions o;
    o.k = 4;
    const Retrieval r = knn_search(db, q, o);
    QCOMPARE(r.preds.data, (std::vector<int64_t>{1, 0, 2, 3}));
    const double x = double(0.9f), y = double(0.1f);
    const double expect[4] = {(x - 1) * (x - 1) + y * y, x * x + y * y, x * x + (y - 2) * (y - 2),
                              (x - 3) * (x - 3) + (y - 3) * (y - 3)};
    for (int i = 0; i < 4; ++i) QCOMPARE(r.dists(0, i), float(expect[i]));
  }

  void tiesGoToTheLowerIndex() {
    // Rows 1, 3 and 4 are the same point; 0 and 2 are at equal distance on
    // opposite sides of the query.
    const MatrixF db = rows({{1, 0}, {5, 5}, {-1, 0}, {5, 5}, {5, 5}});
    const MatrixF q = rows({{0, 0}, {5, 5}});
    KnnOptions o;
    o.k = 5;
    const Retrieval r = knn_search(db, q, o);
    QCOMPARE(r.preds(0, 0), int64_t(0));
    QCOMPARE(r.preds(0, 1), int64_t(2));
    QCOMPARE(r.preds(1, 0), int64_t(1));
    QCOMPARE(r.preds(1, 1), int64_t(3));
    QCOMPARE(r.preds(1, 2), int64_t(4));
    QCOMPARE(r.dists(1, 0), 0.0f);
  }

  void kIsClampedToTheDatabase() {
    const MatrixF db = rows({{0}, {1}});
    KnnOptions o;
    o.k = 10;
    const Retrieval r = knn_search(db, rows({{0.2f}}), o);
    QCOMPARE(r.k(), int64_t(2));
  }

  // Tiny blocks must give exactly the results of one block.
  void blockingDoesNotChangeResults() {
    std::mt19937 rng(3);
    std::normal_distribution<float> g;
    MatrixF db(257, 33), q(71, 33);
    for (auto& v : db.data) v = g(rng);
    for (auto& v : q.data) v = g(rng);
    KnnOptions whole;
    whole.k = 12;
    whole.query_block = 1000;
    whole.db_block = 1000;
    KnnOptions tiny = whole;
    tiny.query_block = 5;
    tiny.db_block = 7;
    const Retrieval a = knn_search(db, q, whole), b = knn_search(db, q, tiny);
    QCOMPARE(a.preds.data, b.preds.data);
    QCOMPARE(a.dists.data, b.dists.data);
    // And equal a brute-force double-precision ranking.
    for (int64_t i = 0; i < q.rows; ++i) {
      std::vector<std::pair<double, int64_t>> all;
      for (int64_t j = 0; j < db.rows; ++j) {
        double s = 0;
        for (int64_t d = 0; d < q.cols; ++d)
          s += (double(q(i, d)) - db(j, d)) * (double(q(i, d)) - db(j, d));
        all.push_back({s, j});
      }
      std::sort(all.begin(), all.end());
      for (int64_t k = 0; k < 12; ++k) QCOMPARE(a.preds(i, k), all[size_t(k)].second);
    }
  }

  // A database streamed in blocks of any size ranks exactly as the whole
  // database does, by L2 and by MLS, ties across blocks included.
  void streamedDatabaseGivesTheWholeRanking() {
    std::mt19937 rng(11);
    std::normal_distribution<float> g;
    std::uniform_real_distribution<float> pos(0.2f, 2.0f);
    MatrixF db(300, 17), dbs(300, 17), q(40, 17), qs(40, 17);
    for (auto& v : db.data) v = g(rng);
    for (auto& v : q.data) v = g(rng);
    for (auto& v : dbs.data) v = pos(rng);
    for (auto& v : qs.data) v = pos(rng);
    // Equal rows in different blocks, and a query on one of them: ties that
    // must go to the lower index.
    for (int64_t r : {120, 299}) {
      std::copy(db.row(3), db.row(3) + db.cols, db.row(r));
      std::copy(dbs.row(3), dbs.row(3) + dbs.cols, dbs.row(r));
    }
    std::copy(db.row(3), db.row(3) + db.cols, q.row(0));
    std::copy(dbs.row(3), dbs.row(3) + dbs.cols, qs.row(0));
    KnnOptions ko;
    ko.k = 9;
    MlsOptions mo;
    mo.k = 9;
    const Retrieval l2 = knn_search(db, q, ko);
    const Retrieval mls = mls_search(db, dbs, q, qs, mo);
    QCOMPARE(l2.preds(0, 0), int64_t(3));
    QCOMPARE(l2.preds(0, 1), int64_t(120));
    QCOMPARE(l2.preds(0, 2), int64_t(299));
    for (const std::vector<int64_t>& cuts :
         {std::vector<int64_t>{300}, {1, 2, 3, 300}, {5, 121, 122, 298, 300}, {150, 300}}) {
      RankingStream sl2(q, MatrixF(), RankingScore::kL2, 9), smls(q, qs, RankingScore::kMls, 9);
      int64_t r0 = 0;
      for (int64_t r1 : cuts) {
        sl2.add(row_block(db, r0, r1), MatrixF());
        smls.add(row_block(db, r0, r1), row_block(dbs, r0, r1));
        r0 = r1;
      }
      QCOMPARE(sl2.rows_seen(), int64_t(300));
      const Retrieval a = sl2.result(), b = smls.result();
      QCOMPARE(a.preds.data, l2.preds.data);
      QCOMPARE(a.dists.data, l2.dists.data);
      QCOMPARE(b.preds.data, mls.preds.data);
      QCOMPARE(b.dists.data, mls.dists.data);
    }
    // K is clamped to the rows seen; an empty stream and another D are errors.
    RankingStream few(q, MatrixF(), RankingScore::kL2, 9);
    few.add(row_block(db, 0, 2), MatrixF());
    few.add(row_block(db, 2, 5), MatrixF());
    QCOMPARE(few.result().k(), int64_t(5));
    QCOMPARE(few.result().preds.row(1)[0], knn_search(row_block(db, 0, 5), q, ko).preds(1, 0));
    RankingStream empty(q, MatrixF(), RankingScore::kL2, 9);
    QVERIFY_THROWS_EXCEPTION(StunError, empty.result());
    QVERIFY_THROWS_EXCEPTION(StunError, empty.add(MatrixF(4, 3), MatrixF()));
    QVERIFY_THROWS_EXCEPTION(StunError, RankingStream(q, MatrixF(40, 3), RankingScore::kMls, 9));
  }

  void cancels() {
    const MatrixF db = rows({{0}, {1}});
    JobContext ctx;
    ctx.stop = [] { return true; };
    QVERIFY_THROWS_EXCEPTION(Cancelled, knn_search(db, rows({{0.2f}}), {}, ctx));
  }

  void errors() {
    const MatrixF db = rows({{0, 0}, {1, 1}});
    try {
      knn_search(db, rows({{0, 0, 0}}));
      QFAIL("mismatched D accepted");
    } catch (const StunError& e) {
      QVERIFY(QString(e.what()).contains("D = 2"));
      QVERIFY(QString(e.what()).contains("D = 3"));
    }
    QVERIFY_THROWS_EXCEPTION(StunError, knn_search(MatrixF(0, 2), rows({{0, 0}})));
    MatrixF bad = rows({{0, 0}, {1, NAN}});
    try {
      require_finite(bad, "q.npy");
      QFAIL("NaN accepted");
    } catch (const StunError& e) {
      QCOMPARE(QString(e.what()), QString("q.npy: value at row 1, column 1 is NaN"));
    }
  }

  void positivesByRadius() {
    // Query at the origin; db at 3-4-5 distance exactly 5, at 5.0001, at 0.
    const MatrixD db = utm({{3, 4}, {5.0001, 0}, {0, 0}, {-4, -3}});
    const MatrixD q = utm({{0, 0}, {100, 100}});
    const Positives p = positives_within_radius(db, q, 5.0);
    QCOMPARE(p.count(0), int64_t(3));  // <= r is inclusive
    QVERIFY(p.contains(0, 0) && p.contains(0, 2) && p.contains(0, 3) && !p.contains(0, 1));
    QCOMPARE(p.count(1), int64_t(0));
    QCOMPARE(evaluated_queries(p), (std::vector<int64_t>{0}));
    QVERIFY_THROWS_EXCEPTION(StunError, positives_within_radius(db, MatrixD(1, 3), 5.0));
    QVERIFY_THROWS_EXCEPTION(StunError, validate_positives(p, 3, 4, "x.h5"));
  }

  // The k-d tree result equals brute force on a random clustered city.
  void positivesMatchBruteForce() {
    std::mt19937 rng(11);
    std::normal_distribution<double> g(0, 30);
    MatrixD db(2000, 2), q(500, 2);
    for (auto& v : db.data) v = 584000 + g(rng);
    for (auto& v : q.data) v = 584000 + g(rng);
    const Positives p = positives_within_radius(db, q, 10.0);
    for (int64_t i = 0; i < q.rows; ++i) {
      std::vector<int64_t> expect;
      for (int64_t j = 0; j < db.rows; ++j) {
        const double dx = db(j, 0) - q(i, 0), dy = db(j, 1) - q(i, 1);
        if (dx * dx + dy * dy <= 100.0) expect.push_back(j);
      }
      QCOMPARE(std::vector<int64_t>(p.begin(i), p.end(i)), expect);
    }
  }
};

QTEST_APPLESS_MAIN(KnnTest)
#include "knn_test.moc"
