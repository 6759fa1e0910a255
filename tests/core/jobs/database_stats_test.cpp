// The database side of a ranking (core/jobs/database_stats.h), on a run
// small enough to count by hand, and nearest_metres (core/eval/positives.h).

#include <QtTest>

#include <cmath>

#include "core/eval/positives.h"
#include "core/jobs/database_stats.h"
#include "core/util/error.h"

using namespace stun;

namespace {

// Database at x = 0, 10, 20, 100; queries at x = 1, 19, 50. Rankings:
// q0 (0, 1) right, q1 (2, 0) right, q2 (0, 3) wrong.
struct Tiny {
  PlaceDataset d;
  Retrieval r{MatrixI64(3, 2), MatrixF(3, 2)};
  MethodEvaluation e;
  Tiny() {
    d.utm_db = MatrixD(4, 2);
    d.utm_q = MatrixD(3, 2);
    const double db_x[] = {0, 10, 20, 100}, q_x[] = {1, 19, 50};
    for (int i = 0; i < 4; ++i) d.utm_db(i, 0) = db_x[i];
    for (int i = 0; i < 3; ++i) d.utm_q(i, 0) = q_x[i];
    d.db_images = {"a", "b", "c", "d"};
    d.q_images = {"x", "y", "z"};
    const int64_t preds[3][2] = {{0, 1}, {2, 0}, {0, 3}};
    for (int q = 0; q < 3; ++q)
      for (int k = 0; k < 2; ++k) r.preds(q, k) = preds[q][k];
    e.queries = {0, 1, 2};
    e.correct = {1, 1, 0};
    e.u = {0.1, 0.2, 0.9};
    e.has_uncertainty = true;
  }
};

}  // namespace

class DatabaseStatsTest : public QObject {
  Q_OBJECT
 private Q_SLOTS:
  void counts_and_means_by_hand() {
    const Tiny t;
    const DatabaseStats s = database_stats(t.d, t.r, t.e);
    QCOMPARE(s.top1, (std::vector<int64_t>{2, 0, 1, 0}));
    QCOMPARE(s.wrong_top1, (std::vector<int64_t>{1, 0, 0, 0}));
    QCOMPARE(s.mean_u[0], 0.5);
    QCOMPARE(s.mean_u[2], 0.2);
    QVERIFY(std::isnan(s.mean_u[1]) && std::isnan(s.mean_u[3]));
    QCOMPARE(s.nearest_query_m, (std::vector<double>{1, 9, 1, 50}));
    QCOMPARE(hubness_histogram(s.top1), (std::vector<int64_t>{2, 1, 1}));
    // Without an uncertainty there is no mean.
    Tiny plain;
    plain.e.has_uncertainty = false;
    plain.e.u.clear();
    QVERIFY(std::isnan(database_stats(plain.d, plain.r, plain.e).mean_u[0]));
    // A culled query (not evaluated) counts for nothing.
    Tiny culled;
    culled.e.queries = {0, 1};
    QCOMPARE(database_stats(culled.d, culled.r, culled.e).top1, (std::vector<int64_t>{1, 0, 1, 0}));
  }

  void queries_that_retrieve_an_image() {
    const Tiny t;
    const auto k2 = queries_retrieving(t.r, t.e, 0, 2);
    QCOMPARE(k2.size(), size_t(3));
    QCOMPARE(k2[1].query, int64_t(1));
    QCOMPARE(k2[1].rank, 2);
    QCOMPARE(queries_retrieving(t.r, t.e, 0, 1).size(), size_t(2));
    QCOMPARE(queries_retrieving(t.r, t.e, 0, 10).size(), size_t(3));  // k beyond K
    QVERIFY(queries_retrieving(t.r, t.e, 1, 1).empty());
  }

  void nearest_metres_and_bad_shapes() {
    MatrixD from(2, 2), to(0, 2);
    from(1, 0) = 3;
    from(1, 1) = 4;
    QVERIFY(std::isinf(nearest_metres(from, to)[0]));
    MatrixD origin(1, 2);
    QCOMPARE(nearest_metres(from, origin), (std::vector<double>{0, 5}));
    QVERIFY_THROWS_EXCEPTION(StunError, nearest_metres(MatrixD(2, 3), origin));
    Tiny t;
    // Distances computed once by the caller are used as given, and must fit.
    const std::vector<double> given = {7, 8, 9, 10};
    QCOMPARE(database_stats(t.d, t.r, t.e, &given).nearest_query_m, given);
    const std::vector<double> short_list = {1, 2};
    QVERIFY_THROWS_EXCEPTION(StunError, database_stats(t.d, t.r, t.e, &short_list));
    // Many positions, searched on every thread: the same as one by one.
    MatrixD many(5000, 2), queries(300, 2);
    for (int64_t i = 0; i < many.rows; ++i)
      many(i, 0) = double(i % 97) * 3.5, many(i, 1) = double(i / 97);
    for (int64_t i = 0; i < queries.rows; ++i)
      queries(i, 0) = double(i % 17) * 20.0, queries(i, 1) = double(i % 23) * 2.5;
    const std::vector<double> all = nearest_metres(many, queries);
    for (int64_t i = 0; i < many.rows; i += 499) {
      MatrixD one(1, 2);
      one(0, 0) = many(i, 0);
      one(0, 1) = many(i, 1);
      QCOMPARE(nearest_metres(one, queries)[0], all[size_t(i)]);
    }
    t.r = Retrieval{MatrixI64(2, 2), MatrixF(2, 2)};
    QVERIFY_THROWS_EXCEPTION(StunError, database_stats(t.d, t.r, t.e));
  }
};

QTEST_GUILESS_MAIN(DatabaseStatsTest)
#include "database_stats_test.moc"
