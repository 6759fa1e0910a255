// Runs pooled from several cities (core/retrieval/pooled_run.h), the query
// attributes they carry, the correlations of uncertainty with them
// (core/jobs/nuisance_analysis.h) and conditions on them
// (core/jobs/query_condition.h).
//
// The two cities here share their UTM coordinates exactly, as two MSLS
// cities in different UTM zones can: ranking or positives across cities
// would then find false matches, so every check below fails if the
// partition leaks.

#include <QTemporaryDir>
#include <QtTest>

#include <cmath>

#include "core/eval/random_benchmark.h"
#include "core/io/run_file.h"
#include "core/jobs/evaluate_run.h"
#include "core/jobs/nuisance_analysis.h"
#include "core/jobs/query_condition.h"
#include "core/retrieval/pooled_run.h"
#include "tests/support/expect_error.h"

using namespace stun;

namespace {

Attribute numbers(const std::string& name, std::vector<double> v) {
  return {name, Attribute::Kind::Number, std::move(v), {}};
}
Attribute labels(const std::string& name, std::vector<std::string> v) {
  return {name, Attribute::Kind::Text, {}, std::move(v)};
}

// One city: random descriptors over the same positions for every seed.
RunFile city(uint64_t seed, const std::string& prefix) {
  RandomBenchmarkSpec spec;
  spec.num_db = 200;
  spec.num_queries = 60;
  spec.dim = 12;
  spec.seed = 11;  // the positions
  const RandomBenchmark where = make_random_benchmark(spec);
  spec.seed = seed;  // the descriptors
  const RandomBenchmark b = make_random_benchmark(spec);
  PlaceDataset d;
  d.name = "msls";
  d.split = prefix;
  d.utm_db = where.utm_db;
  d.utm_q = where.utm_q;
  for (int64_t i = 0; i < spec.num_db; ++i)
    d.db_images.push_back(prefix + "/db/" + std::to_string(i));
  for (int64_t i = 0; i < spec.num_queries; ++i)
    d.q_images.push_back(prefix + "/q/" + std::to_string(i));
  std::vector<double> night;
  std::vector<std::string> view;
  for (int64_t i = 0; i < spec.num_queries; ++i) {
    night.push_back(i % 4 == 3 ? 1.0 : 0.0);
    view.push_back(i % 3 == 0 ? "Sideways" : "Forward");
  }
  d.q_attributes = {numbers("night", night), labels("view_direction", view)};
  std::vector<MethodDescriptors> m(2);
  m[0].name = "teacher";
  m[0].kind = "teacher";
  m[1].name = "stun";
  m[1].kind = "stun";
  m[1].q_sigma_sq = b.q_sigma_sq;
  m[1].db_sigma_sq = b.db_sigma_sq;
  for (auto& x : m) {
    x.db_mu = b.db_mu;
    x.q_mu = b.q_mu;
  }
  RunFile run = build_run(d, std::move(m), 10.0, 10);
  run.created = "2026-12-17T00:00:00Z";
  run.tool = "test";
  return run;
}

RunFile pooled() { return pool_runs({{"cph", city(1, "cph")}, {"sf", city(2, "sf")}}); }

}  // namespace

class PooledRunTest : public QObject {
  Q_OBJECT
 private Q_SLOTS:
  void pooling_offsets_the_database_and_adds_the_city() {
    const RunFile a = city(1, "cph"), b = city(2, "sf");
    const RunFile p = pooled();
    QCOMPARE(p.dataset.num_db(), a.dataset.num_db() + b.dataset.num_db());
    QCOMPARE(p.dataset.num_queries(), a.dataset.num_queries() + b.dataset.num_queries());
    QCOMPARE(p.dataset.split, std::string("cph+sf"));
    const Attribute* qc = find_attribute(p.dataset.q_attributes, "city");
    const Attribute* dc = find_attribute(p.dataset.db_attributes, "city");
    QVERIFY(qc && dc && qc->is_text() && dc->is_text());
    QCOMPARE(qc->labels.front(), std::string("cph"));
    QCOMPARE(qc->labels.back(), std::string("sf"));
    QVERIFY(find_attribute(p.dataset.q_attributes, "night"));
    // sf's query 0 ranks sf's database: indices offset by cph's 200.
    const int64_t q = a.dataset.num_queries();
    for (int64_t k = 0; k < 10; ++k) {
      QCOMPARE(p.methods[1].retrieval.preds(q, k),
               b.methods[1].retrieval.preds(0, k) + a.dataset.num_db());
    }
    QCOMPARE(p.positives.count(q), b.positives.count(0));
  }

  void a_city_comes_out_exactly() {
    const RunFile b = city(2, "sf");
    const RunFile p = pooled();
    const auto part = partition_of(p.dataset);
    QVERIFY(part);
    QCOMPARE(part->names, (std::vector<std::string>{"cph", "sf"}));
    const RunFile out = city_run(p, *part, 1);
    QCOMPARE(out.dataset.split, std::string("sf"));
    QCOMPARE(out.dataset.q_images, b.dataset.q_images);
    QCOMPARE(out.dataset.db_images, b.dataset.db_images);
    QCOMPARE(out.positives.offsets, b.positives.offsets);
    QCOMPARE(out.positives.indices, b.positives.indices);
    QCOMPARE(out.methods[1].retrieval.preds.data, b.methods[1].retrieval.preds.data);
    QCOMPARE(out.methods[1].q_sigma_sq.data, b.methods[1].q_sigma_sq.data);
    QCOMPARE(out.dataset.q_attributes.size(), b.dataset.q_attributes.size());
    QCOMPARE(out.dataset.q_attributes[1].labels, b.dataset.q_attributes[1].labels);
  }

  void each_city_evaluates_as_alone_and_the_pool_is_their_union() {
    const RunFile a = city(1, "cph"), b = city(2, "sf");
    const RunFile p = pooled();
    const auto cities = evaluate_cities(p, {});
    QCOMPARE(cities.size(), size_t(2));
    const EvaluatedRun ea = evaluate_run(a), eb = evaluate_run(b), ep = evaluate_run(p);
    for (size_t m = 0; m < 2; ++m) {
      QCOMPARE(cities[0].second.methods[m].second.recall.at(1), ea.methods[m].second.recall.at(1));
      QCOMPARE(cities[1].second.methods[m].second.recall.at(5), eb.methods[m].second.recall.at(5));
      const double pooled_r1 =
          (ea.methods[m].second.recall.at(1) * double(ea.methods[m].second.num_evaluated) +
           eb.methods[m].second.recall.at(1) * double(eb.methods[m].second.num_evaluated)) /
          double(ea.methods[m].second.num_evaluated + eb.methods[m].second.num_evaluated);
      QVERIFY(std::fabs(ep.methods[m].second.recall.at(1) - pooled_r1) < 1e-12);
    }
    QVERIFY(evaluate_cities(a, {}).empty());  // not pooled
  }

  // A new radius and a deeper ranking are recomputed within each city: with
  // shared coordinates, a leak would double the positives.
  void recomputation_stays_within_each_city() {
    const RunFile a = city(1, "cph"), p = pooled();
    EvaluateRunOptions o;
    o.radius_m = 30.0;
    o.eval.n_values = {1, 5, 20};
    const EvaluatedRun ep = evaluate_run(p, o);
    const EvaluatedRun ea = evaluate_run(a, o);
    const Positives pa = positives_within_radius(a.dataset.utm_db, a.dataset.utm_q, 30.0);
    for (int64_t q = 0; q < a.dataset.num_queries(); ++q) {
      QCOMPARE(ep.positives.count(q), pa.count(q));
      QCOMPARE(ep.positives.count(q + a.dataset.num_queries()), pa.count(q));
    }
    const double r20_a = ea.methods[1].second.recall.at(20);
    const auto cities = evaluate_cities(p, o);
    QCOMPARE(cities[0].second.methods[1].second.recall.at(20), r20_a);
    const Retrieval r = partitioned_knn(p.methods[1].db_mu, p.methods[1].q_mu,
                                        KnnOptions{20, 1024, 16384}, partition_of(p.dataset));
    for (int64_t q = 0; q < r.num_queries(); ++q) {
      const bool sf = q >= a.dataset.num_queries();
      for (int64_t k = 0; k < r.k(); ++k) QCOMPARE(r.preds(q, k) >= a.dataset.num_db(), sf);
    }
  }

  void pooled_runs_round_trip_with_their_attributes() {
    QTemporaryDir dir;
    const std::string f = dir.filePath("pooled.h5").toStdString();
    const RunFile p = pooled();
    write_run_file(f, p);
    const RunFile back = read_run_file(f);
    QCOMPARE(back.dataset.q_attributes.size(), p.dataset.q_attributes.size());
    for (size_t i = 0; i < p.dataset.q_attributes.size(); ++i) {
      QCOMPARE(back.dataset.q_attributes[i].name, p.dataset.q_attributes[i].name);
      QCOMPARE(int(back.dataset.q_attributes[i].kind), int(p.dataset.q_attributes[i].kind));
      QCOMPARE(back.dataset.q_attributes[i].numbers, p.dataset.q_attributes[i].numbers);
      QCOMPARE(back.dataset.q_attributes[i].labels, p.dataset.q_attributes[i].labels);
    }
    QCOMPARE(find_attribute(back.dataset.db_attributes, "city")->labels,
             find_attribute(p.dataset.db_attributes, "city")->labels);
    QVERIFY(partition_of(back.dataset));
  }

  void mismatched_cities_are_refused_by_name() {
    RunFile b = city(2, "sf");
    b.methods.pop_back();
    EXPECT_STUN_ERROR(pool_runs({{"cph", city(1, "cph")}, {"sf", b}}), "sf", "methods");
    EXPECT_STUN_ERROR(pool_runs({{"cph", city(1, "cph")}, {"cph", city(2, "cph")}}), "cph",
                      "twice");
    RunFile p = pooled();
    p.dataset.db_attributes.clear();
    EXPECT_STUN_ERROR(partition_of(p.dataset), "city", "both");
    // A bad attribute is refused when written.
    RunFile bad = city(1, "cph");
    bad.dataset.q_attributes.push_back(numbers("haze", {1.0, 2.0}));
    QTemporaryDir dir;
    EXPECT_STUN_ERROR(write_run_file(dir.filePath("x.h5").toStdString(), bad), "haze",
                      "2 values for 60 query images");
    QVERIFY(!QFile::exists(dir.filePath("x.h5")));
  }

  void correlations_use_numbers_and_one_indicator_per_level() {
    RunFile run = city(1, "cph");
    // An attribute equal to the uncertainty has rho 1, its negation -1; NaN
    // values are left out of the count.
    MethodRecord& s = run.methods[1];
    std::vector<double> u(size_t(run.dataset.num_queries()));
    for (int64_t q = 0; q < run.dataset.num_queries(); ++q) {
      double sum = 0;
      for (int64_t j = 0; j < s.q_sigma_sq.cols; ++j) sum += s.q_sigma_sq(q, j);
      u[size_t(q)] = sum / double(s.q_sigma_sq.cols);
    }
    std::vector<double> minus = u, gappy = u;
    for (double& v : minus) v = -v;
    gappy[0] = std::nan("");
    run.dataset.q_attributes.push_back(numbers("same", u));
    run.dataset.q_attributes.push_back(numbers("minus", minus));
    run.dataset.q_attributes.push_back(numbers("gappy", gappy));
    const AttributeCorrelations c = attribute_correlations(run);
    QCOMPARE(c.attributes,
             (std::vector<std::string>{"night", "view_direction=Sideways", "view_direction=Forward",
                                       "same", "minus", "gappy"}));
    QCOMPARE(c.rows.size(), size_t(1));  // only stun has an uncertainty
    QCOMPARE(c.rows[0].method, std::string("stun"));
    QVERIFY(std::fabs(c.rows[0].rho[3] - 1.0) < 1e-12);
    QVERIFY(std::fabs(c.rows[0].rho[4] + 1.0) < 1e-12);
    QVERIFY(std::fabs(c.rows[0].rho[5] - 1.0) < 1e-12);
    QCOMPARE(c.counts[5], run.dataset.num_queries() - 1);
    // The two indicators of a two-level attribute are exact opposites.
    QVERIFY(std::fabs(c.rows[0].rho[1] + c.rows[0].rho[2]) < 1e-12);
    const std::string table = format_attribute_correlations(c);
    QVERIFY(table.find("view_direction=Sideways") != std::string::npos);
    QVERIFY(attribute_correlations_csv(c).find("attribute,queries,spearman_stun") == 0);
  }

  // A slice of queries keeps the whole database and carries every per-query
  // row along, in the order given; evaluating it is evaluating those queries.
  void a_query_slice_is_those_queries_alone() {
    const RunFile run = city(1, "cph");
    const std::vector<int64_t> qs = {7, 3, 40, 12};
    const RunFile s = query_slice(run, qs);
    QCOMPARE(s.dataset.num_queries(), int64_t(4));
    QCOMPARE(s.dataset.num_db(), run.dataset.num_db());
    QCOMPARE(s.positives.num_queries(), int64_t(4));
    for (size_t i = 0; i < qs.size(); ++i) {
      const int64_t q = qs[i];
      QCOMPARE(s.dataset.q_images[i], run.dataset.q_images[size_t(q)]);
      QCOMPARE(s.dataset.utm_q(int64_t(i), 1), run.dataset.utm_q(q, 1));
      QCOMPARE(s.dataset.q_attributes[0].numbers[i],
               run.dataset.q_attributes[0].numbers[size_t(q)]);
      QCOMPARE(s.dataset.q_attributes[1].labels[i], run.dataset.q_attributes[1].labels[size_t(q)]);
      QCOMPARE(std::vector<int64_t>(s.positives.begin(int64_t(i)), s.positives.end(int64_t(i))),
               std::vector<int64_t>(run.positives.begin(q), run.positives.end(q)));
      for (size_t m = 0; m < run.methods.size(); ++m) {
        const MethodRecord& a = s.methods[m];
        const MethodRecord& b = run.methods[m];
        QCOMPARE(a.retrieval.preds(int64_t(i), 0), b.retrieval.preds(q, 0));
        QCOMPARE(a.retrieval.dists(int64_t(i), 2), b.retrieval.dists(q, 2));
        QCOMPARE(a.q_mu(int64_t(i), 5), b.q_mu(q, 5));
        if (b.q_sigma_sq.cols > 0) QCOMPARE(a.q_sigma_sq(int64_t(i), 0), b.q_sigma_sq(q, 0));
        QCOMPARE(a.db_mu.rows, b.db_mu.rows);
      }
    }
    // Sorted indices take the other path through drop_images: the same rows.
    const RunFile sorted = query_slice(run, {3, 7, 12, 40});
    QCOMPARE(sorted.dataset.q_images[1], s.dataset.q_images[0]);
    QCOMPARE(sorted.dataset.q_attributes[1].labels[3], s.dataset.q_attributes[1].labels[2]);
    // Evaluated alone: the slice's recall is the mean over those queries.
    const EvaluatedRun whole = evaluate_run(run);
    const EvaluatedRun part = evaluate_run(sorted);
    const MethodEvaluation& w = whole.methods[1].second;
    const MethodEvaluation& p = part.methods[1].second;
    int right = 0, evaluated = 0;
    for (int64_t q : {3, 7, 12, 40}) {
      if (run.positives.count(q) == 0) continue;
      ++evaluated;
      right += w.correct[size_t(q)];
    }
    QCOMPARE(p.num_evaluated, int64_t(evaluated));
    QCOMPARE(p.recall.at(1), double(right) / evaluated);
    QVERIFY_THROWS_EXCEPTION(StunError, query_slice(run, {1, 1}));
    QVERIFY_THROWS_EXCEPTION(StunError, query_slice(run, {60}));
  }

  void conditions_filter_on_numbers_and_text() {
    const RunFile run = city(1, "cph");
    const auto& attrs = run.dataset.q_attributes;
    const int64_t n = run.dataset.num_queries();
    auto count = [&](const std::string& text) {
      const auto pass = match_query_condition(parse_query_condition(text, attrs), attrs, n);
      return std::count(pass.begin(), pass.end(), 1);
    };
    QCOMPARE(count(""), long(n));
    QCOMPARE(count("night = 1"), long(15));
    QCOMPARE(count("night == 1"), long(15));
    QCOMPARE(count("night != 1"), long(45));
    QCOMPARE(count("view_direction = Sideways"), long(20));
    QCOMPARE(count("view_direction = 'Sideways'"), long(20));
    // i % 4 == 3 and i % 3 == 0: 3, 15, 27, 39, 51.
    QCOMPARE(count("night >= 0.5 AND view_direction = \"Sideways\""), long(5));
    QCOMPARE(count("night < 1 and night > 0"), long(0));
    QCOMPARE(to_string(parse_query_condition("night>=1 and view_direction!=Forward", attrs)),
             std::string("night >= 1 and view_direction != Forward"));
    EXPECT_STUN_ERROR(parse_query_condition("haze > 0.3", attrs), "haze",
                      "known: night, view_direction");
    EXPECT_STUN_ERROR(parse_query_condition("view_direction > 2", attrs), "view_direction",
                      "only = and !=");
    EXPECT_STUN_ERROR(parse_query_condition("night = dark", attrs), "dark", "not");
    EXPECT_STUN_ERROR(parse_query_condition("night 1", attrs), "night 1", "expected");
    EXPECT_STUN_ERROR(parse_query_condition("night = 1 and", attrs), "and", "empty clause");
    EXPECT_STUN_ERROR(parse_query_condition("night =", attrs), "night =", "no value");
  }
};

QTEST_GUILESS_MAIN(PooledRunTest)
#include "pooled_run_test.moc"
