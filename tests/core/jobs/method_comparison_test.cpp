// One method against another (core/jobs/method_comparison.h) on queries
// few enough to count by hand.

#include <QtTest>

#include <cmath>

#include "core/jobs/method_comparison.h"
#include "core/util/error.h"

using namespace stun;

namespace {

// Five queries, query 4 culled (not evaluated).
MethodEvaluation method(std::vector<char> correct, std::vector<double> u) {
  MethodEvaluation e;
  e.num_queries = 5;
  e.num_evaluated = 4;
  e.queries = {0, 1, 2, 3};
  e.correct = std::move(correct);
  e.has_uncertainty = !u.empty();
  e.u = std::move(u);
  return e;
}

}  // namespace

class MethodComparisonTest : public QObject {
  Q_OBJECT
 private Q_SLOTS:
  void four_cases_by_hand() {
    const MethodEvaluation a = method({1, 1, 0, 0, 1}, {0.1, 0.2, 0.3, 0.4, 0.5});
    const MethodEvaluation b = method({1, 0, 1, 0, 0}, {0.4, 0.3, 0.2, 0.1, 0.0});
    const MethodComparison c = compare_methods(a, b);
    QCOMPARE(c.agreement, (std::vector<int8_t>{0, 1, 2, 3, kNotEvaluated}));
    QCOMPARE(c.counts, (std::array<int64_t, 4>{1, 1, 1, 1}));
    QVERIFY(c.both_uncertain);
    QCOMPARE(c.queries, (std::vector<int64_t>{0, 1, 2, 3}));
    QCOMPARE(c.u_b, (std::vector<double>{0.4, 0.3, 0.2, 0.1}));
    // Reversed orders: rho -1; the culled query's u is not used.
    QCOMPARE(c.rho, -1.0);
    QCOMPARE(agreement_mask(c, Agreement::OnlyARight), (std::vector<char>{0, 1, 0, 0, 0}));
    QCOMPARE(agreement_mask(c, Agreement::BothWrong), (std::vector<char>{0, 0, 0, 1, 0}));
    QCOMPARE(agreement_label(Agreement::OnlyBRight, "stun", "teacher:l2"),
             std::string("stun wrong, teacher:l2 right"));
  }

  void without_an_uncertainty_no_rho() {
    const MethodEvaluation a = method({1, 1, 0, 0, 1}, {0.1, 0.2, 0.3, 0.4, 0.5});
    const MethodEvaluation b = method({1, 1, 1, 1, 1}, {});
    const MethodComparison c = compare_methods(a, b);
    QVERIFY(!c.both_uncertain);
    QVERIFY(c.u_a.empty());
    QCOMPARE(c.counts, (std::array<int64_t, 4>{2, 0, 2, 0}));
    // Against itself every query agrees and rho is 1.
    const MethodComparison self = compare_methods(a, a);
    QCOMPARE(
        self.counts[size_t(Agreement::OnlyARight)] + self.counts[size_t(Agreement::OnlyBRight)],
        int64_t(0));
    QCOMPARE(self.rho, 1.0);
    // A constant uncertainty has no rank correlation.
    const MethodComparison flat = compare_methods(a, method({1, 1, 1, 1, 1}, {2, 2, 2, 2, 2}));
    QVERIFY(std::isnan(flat.rho));
  }

  void every_pair_as_csv() {
    const MethodEvaluation a = method({1, 1, 0, 0, 1}, {0.1, 0.2, 0.3, 0.4, 0.5});
    const MethodEvaluation b = method({1, 0, 1, 0, 0}, {0.4, 0.3, 0.2, 0.1, 0.0});
    const MethodEvaluation c = method({1, 1, 1, 1, 1}, {});
    const std::string csv = method_comparisons_csv({{"a", &a}, {"b,2", &b}, {"c", &c}});
    QCOMPARE(csv, std::string("method_a,method_b,queries,both_right,a_right_b_wrong,"
                              "a_wrong_b_right,both_wrong,spearman_rho\n"
                              "a,\"b,2\",4,1,1,1,1,-1\n"
                              "a,c,4,2,0,2,0,\n"
                              "\"b,2\",c,4,2,0,2,0,\n"));
  }

  void different_queries_refused() {
    MethodEvaluation a = method({1, 1, 0, 0, 1}, {});
    MethodEvaluation b = method({1, 1, 0, 0, 1}, {});
    b.queries = {0, 1, 2};
    b.num_evaluated = 3;
    QVERIFY_THROWS_EXCEPTION(StunError, compare_methods(a, b));
    b = a;
    b.correct.pop_back();
    QVERIFY_THROWS_EXCEPTION(StunError, compare_methods(a, b));
  }
};

QTEST_APPLESS_MAIN(MethodComparisonTest)
#include "method_comparison_test.moc"
