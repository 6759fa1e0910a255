// Derived methods (core/jobs/derived_methods.h): "<base>:<kind>" records
// added to a run with the base's ranking and the formulas' values, evaluated
// like learned variances (evaluate_run), never written to a run file, and
// refused or noted by name when a base cannot give a kind. pfe_mls bases
// read the L2 distances of their means along the MLS ranking.

#include <QTemporaryDir>
#include <QtTest>

#include <cmath>

#include "core/eval/random_benchmark.h"
#include "core/jobs/derived_methods.h"
#include "core/jobs/evaluate_run.h"
#include "core/jobs/nuisance_analysis.h"
#include "tests/support/expect_error.h"

using namespace stun;

namespace {

// A random run: "teacher" (no variance), "stun" (variances), and "mls", a
// pfe_mls method whose stored distances are -MLS-like scores (here: minus
// the teacher's) along the teacher's ranking.
RunFile make_run(int64_t k = 10) {
  RandomBenchmarkSpec spec;
  spec.num_db = 300;
  spec.num_queries = 120;
  spec.dim = 16;
  const RandomBenchmark b = make_random_benchmark(spec);
  PlaceDataset d;
  d.name = "random";
  d.utm_db = b.utm_db;
  d.utm_q = b.utm_q;
  d.db_images.assign(size_t(spec.num_db), "");
  d.q_images.assign(size_t(spec.num_queries), "");
  std::vector<MethodDescriptors> m(3);
  m[0].name = "teacher";
  m[0].kind = "teacher";
  m[1].name = "stun";
  m[1].kind = "stun";
  m[1].q_sigma_sq = b.q_sigma_sq;
  m[1].db_sigma_sq = b.db_sigma_sq;
  m[2].name = "mls";
  m[2].kind = "pfe_mls";
  m[2].q_sigma_sq = b.q_sigma_sq;
  m[2].db_sigma_sq = b.db_sigma_sq;
  for (auto& x : m) {
    x.db_mu = b.db_mu;
    x.q_mu = b.q_mu;
  }
  RunFile run = build_run(d, std::move(m), 10.0, k);
  run.created = "2026-12-17T00:00:00Z";
  run.tool = "test";
  for (float& v : run.methods[2].retrieval.dists.data) v = -v - 5.0f;
  return run;
}

std::vector<std::string> names(const RunFile& run) {
  std::vector<std::string> out;
  for (const auto& m : run.methods) out.push_back(m.name);
  return out;
}

}  // namespace

class DerivedMethodsTest : public QObject {
  Q_OBJECT
 private Q_SLOTS:
  void default_bases_are_the_methods_without_variance() {
    RunFile run = make_run();
    QCOMPARE(default_derived_bases(run), std::vector<std::string>{"teacher"});
    const auto notes = add_derived_methods(run, {});
    QVERIFY(notes.empty());
    QCOMPARE(names(run), (std::vector<std::string>{"teacher", "stun", "mls", "teacher:l2",
                                                   "teacher:pa", "teacher:sue"}));
    const MethodRecord* l2 = run.find_method("teacher:l2");
    QVERIFY(l2 && l2->is_derived());
    QCOMPARE(l2->base, std::string("teacher"));
    QCOMPARE(l2->q_u, l2_uncertainty(run.methods[0].retrieval));
    QCOMPARE(run.find_method("teacher:sue")->q_u,
             sue_uncertainty(run.methods[0].retrieval, run.dataset.utm_db));
    QCOMPARE(query_uncertainty(*l2), l2->q_u);
    QCOMPARE(query_uncertainty(run.methods[1]), scalar_uncertainty(run.methods[1].q_sigma_sq));
    QVERIFY(query_uncertainty(run.methods[0]).empty());
    // Adding again replaces, never duplicates.
    add_derived_methods(run, {});
    QCOMPARE(run.methods.size(), size_t(6));
    remove_derived_methods(run);
    QCOMPARE(run.methods.size(), size_t(3));
  }

  void evaluated_like_a_learned_variance() {
    RunFile run = make_run();
    add_derived_methods(run, {});
    const EvaluatedRun ev = evaluate_run(run);
    QCOMPARE(ev.methods.size(), size_t(6));
    const MethodEvaluation& teacher = ev.methods[0].second;
    const MethodEvaluation& pa = ev.methods[4].second;
    QCOMPARE(ev.methods[4].first, std::string("teacher:pa"));
    QVERIFY(!teacher.has_uncertainty);
    QVERIFY(teacher.decision_by_distance);
    QVERIFY(pa.has_uncertainty);
    QVERIFY(!pa.decision_by_distance);
    QCOMPARE(pa.u, run.find_method("teacher:pa")->q_u);
    QCOMPARE(pa.recall.at(1), teacher.recall.at(1));  // the base's ranking
    QVERIFY(!pa.calibration.metrics.empty());
    QCOMPARE(pa.cleaning.fractions.size(), size_t(10));
    // The L2 score ranks as the teacher's own by-distance decision does.
    QCOMPARE(ev.methods[3].second.decision.auc_pr, teacher.decision.auc_pr);
    QCOMPARE(ev.derived_from.at("teacher:sue"), std::string("teacher"));
    const auto j = ev.to_json();
    QCOMPARE(j["methods"]["teacher:sue"]["derived_from"].get<std::string>(),
             std::string("teacher"));
    QVERIFY(j["methods"]["teacher:sue"].contains("ece"));
    QCOMPARE(j["methods"]["teacher"]["decision"]["ranked_by"].get<std::string>(),
             std::string("top-1 distance"));
    QCOMPARE(j["methods"]["teacher:sue"]["decision"]["ranked_by"].get<std::string>(),
             std::string("uncertainty"));
  }

  void never_written_to_a_run_file() {
    QTemporaryDir dir;
    RunFile run = make_run();
    add_derived_methods(run, {});
    const std::string path = dir.filePath("run.h5").toStdString();
    write_run_file(path, run);
    const RunFile back = read_run_file(path);
    QCOMPARE(names(back), (std::vector<std::string>{"teacher", "stun", "mls"}));
    // A record of kind "derived" without its values is refused by name.
    RunFile bad = make_run();
    MethodRecord m = bad.methods[0];
    m.name = "teacher:l2";
    m.kind = "derived";
    m.base = "teacher";
    bad.methods.push_back(m);
    EXPECT_STUN_ERROR(validate_run(bad, "run.h5"), "/methods/teacher:l2", "never stored");
    bad.methods.back().q_u.assign(size_t(bad.dataset.num_queries()), 1.0);
    bad.methods.back().base = "gone";
    EXPECT_STUN_ERROR(validate_run(bad, "run.h5"), "'gone'", "does not hold");
  }

  void pfe_mls_reads_the_l2_distances_of_its_means() {
    RunFile run = make_run();
    DerivedOptions o;
    o.bases = {"mls"};
    add_derived_methods(run, o);
    // Its ranking is the teacher's, its stored dists are not distances; the
    // derived L2 is the teacher's L2 all the same.
    QCOMPARE(run.find_method("mls:l2")->q_u, l2_uncertainty(run.methods[0].retrieval));
    QVERIFY(run.find_method("mls:l2")->notes.find("MLS ranking") != std::string::npos);
    // Without descriptors it cannot: refused for a named base.
    RunFile shapes = make_run();
    shapes.methods[2].q_mu = MatrixF();
    shapes.methods[2].db_mu = MatrixF();
    EXPECT_STUN_ERROR(add_derived_methods(shapes, o), "'mls:l2'", "not loaded");
  }

  void bases_that_cannot_give_a_kind() {
    RunFile run = make_run(1);
    // Default bases: PA is noted, not derived; SUE uses the one match.
    auto notes = add_derived_methods(run, {});
    QCOMPARE(names(run),
             (std::vector<std::string>{"teacher", "stun", "mls", "teacher:l2", "teacher:sue"}));
    QCOMPARE(notes.size(), size_t(2));
    QVERIFY(notes[0].find("'teacher:pa' is not defined") != std::string::npos);
    QVERIFY(notes[1].find("top 1 matches, not 10") != std::string::npos);
    // Named: an error.
    DerivedOptions o;
    o.bases = {"teacher"};
    EXPECT_STUN_ERROR(add_derived_methods(run, o), "'teacher:pa'", "K = 1");
    o.strict = false;
    QCOMPARE(add_derived_methods(run, o).size(), size_t(2));
    o.bases = {"nobody"};
    EXPECT_STUN_ERROR(add_derived_methods(run, o), "'nobody'", "the run has: teacher, stun");
    // Explicitly none.
    DerivedOptions none;
    none.explicit_bases = true;
    add_derived_methods(run, none);
    QCOMPARE(run.methods.size(), size_t(3));
  }

  void nuisance_correlations_include_derived_methods() {
    RunFile run = make_run();
    add_derived_methods(run, {});
    std::map<std::string, std::vector<double>> nuis;
    for (const auto& c : nuisance_columns()) {
      std::vector<double> v;
      for (int64_t q = 0; q < run.dataset.num_queries(); ++q) v.push_back(double(q % 7));
      nuis[c] = v;
    }
    const auto rows = nuisance_correlations(run, nuis);
    std::vector<std::string> got;
    for (const auto& r : rows) got.push_back(r.method);
    QCOMPARE(got,
             (std::vector<std::string>{"stun", "mls", "teacher:l2", "teacher:pa", "teacher:sue"}));
  }
};

QTEST_APPLESS_MAIN(DerivedMethodsTest)
#include "derived_methods_test.moc"
