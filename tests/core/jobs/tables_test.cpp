// Metrics tables from the one column registry (core/eval/table.h): Table I's
// columns and the experiment's extras, the single CSV dialect shared by
// `stun eval`'s table (format_table_csv) and the experiment's tables over
// seeds (format_seed_table_csv), bold best values, quoting, and an unknown
// column refused by name.

#include <QtTest>

#include <cmath>
#include <sstream>

#include "core/eval/random_benchmark.h"
#include "core/eval/table.h"
#include "core/jobs/evaluate_run.h"
#include "core/jobs/experiment.h"
#include "tests/support/expect_error.h"

using namespace stun;

namespace {

// Two methods on one random benchmark: "plain" without a variance and
// "sigma" with one.
EvaluatedRun two_methods() {
  RandomBenchmarkSpec spec;
  spec.num_db = 400;
  spec.num_queries = 200;
  spec.dim = 16;
  const RandomBenchmark b = make_random_benchmark(spec);
  PlaceDataset d;
  d.utm_db = b.utm_db;
  d.utm_q = b.utm_q;
  d.db_images.assign(size_t(spec.num_db), "");
  d.q_images.assign(size_t(spec.num_queries), "");
  std::vector<MethodDescriptors> m(2);
  m[0].name = "plain";
  m[0].db_mu = b.db_mu;
  m[0].q_mu = b.q_mu;
  m[1].name = "sigma, \"quoted\"";
  m[1].db_mu = b.db_mu;
  m[1].q_mu = b.q_mu;
  m[1].q_sigma_sq = b.q_sigma_sq;
  return evaluate_run(build_run(d, std::move(m), 10.0, 10));
}

std::vector<std::string> split(const std::string& line, char sep = ',') {
  std::vector<std::string> out;
  std::string cur;
  bool quoted = false;
  for (char c : line) {
    if (c == '"') quoted = !quoted;
    if (c == sep && !quoted) {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

std::vector<std::string> lines(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

}  // namespace

class TablesTest : public QObject {
  Q_OBJECT
  EvaluatedRun run_ = two_methods();

  std::vector<TableRow> rows() const {
    std::vector<TableRow> r;
    for (const auto& [name, e] : run_.methods) r.push_back({name, &e});
    return r;
  }

 private slots:
  void registryHoldsTableOneAndTheExtras() {
    std::vector<std::string> keys;
    for (const TableColumn& c : all_table_columns()) keys.push_back(c.key);
    const std::vector<std::string> want{"r@1",
                                        "r@5",
                                        "r@10",
                                        "mAP@1",
                                        "mAP@5",
                                        "mAP@10",
                                        "AP",
                                        "ECE_r@1",
                                        "ECE_r@5",
                                        "ECE_r@10",
                                        "ECE_mAP@1",
                                        "ECE_mAP@5",
                                        "ECE_mAP@10",
                                        "ECE_AP",
                                        "AUC-PR",
                                        "AUROC",
                                        "R@100P",
                                        "EP",
                                        "ECE_r@1_equal_mass",
                                        "cleaning_gain",
                                        "AUSE",
                                        "u_spread",
                                        "u_min",
                                        "u_max"};
    QCOMPARE(keys, want);
    QCOMPARE(metrics_table_columns().size(), size_t(18));
    QCOMPARE(decision_columns().front().group, std::string("AUC-PR / AUROC / R@100%P / EP"));
    const auto t1 = table1_columns({1, 20});
    QCOMPARE(t1.size(), size_t(2 * 4 + 2));
    QCOMPARE(t1.front().group, std::string("r@1/20"));
    QCOMPARE(t1.back().key, std::string("ECE_AP"));
    EXPECT_STUN_ERROR(table_columns({"r@1", "ECE r@1"}), "'ECE r@1'", "unknown table column");
  }

  void columnsReadTheEvaluation() {
    const MethodEvaluation& plain = run_.methods[0].second;
    const MethodEvaluation& sigma = run_.methods[1].second;
    const auto c = table_columns({"r@5", "ECE_r@1", "cleaning_gain", "u_min", "u_max"});
    QCOMPARE(c[0].get(plain), plain.recall.at(5));
    QVERIFY(std::isnan(c[1].get(plain)));  // no variance, no calibration
    QCOMPARE(c[1].get(sigma), sigma.calibration.find({MetricSpec::Kind::Recall, 1})->ece);
    QCOMPARE(c[2].get(sigma), sigma.cleaning.improvement);
    QVERIFY(c[3].get(sigma) <= c[4].get(sigma));
    QVERIFY(c[3].scale && !c[0].scale);
    QCOMPARE(int(c[3].better), int(TableColumn::Better::Neither));
    // The decision metrics: by the variance, or (no variance) by the top-1
    // distance, marked so in every table.
    const auto d = table_columns({"AUC-PR", "R@100P", "EP"});
    QCOMPARE(d[0].get(sigma), sigma.decision.auc_pr);
    QCOMPARE(d[1].get(sigma), sigma.decision.recall_at_100p);
    QCOMPARE(d[2].get(plain), plain.decision.ep);
    QVERIFY(table_cell_marked(d[0], plain));
    QVERIFY(!table_cell_marked(d[0], sigma));
    QVERIFY(!table_cell_marked(c[0], plain));
    QVERIFY(format_table_text(rows()).find(kDecisionByDistanceNote) != std::string::npos);
    QVERIFY(format_table_markdown(rows()).find("\\*") != std::string::npos);
    QVERIFY(format_table_latex(rows()).find("$^{*}$") != std::string::npos);
    const std::vector<TableRow> only_sigma{rows()[1]};
    QVERIFY(format_table_text(only_sigma).find(kDecisionByDistanceNote) == std::string::npos);
  }

  // stun eval's CSV: one column per key, numbers at %.9g, empty where a
  // method has none, names quoted when they need it.
  void evalCsvIsTheDialect() {
    const auto l = lines(format_table_csv(rows()));
    QCOMPARE(l.size(), size_t(3));
    std::vector<std::string> header = split(l[0]);
    QCOMPARE(header.front(), std::string("method"));
    header.erase(header.begin());
    std::vector<std::string> keys;
    for (const TableColumn& c : metrics_table_columns()) keys.push_back(c.key);
    QCOMPARE(header, keys);
    const auto plain = split(l[1]);
    QCOMPARE(plain[1], csv_number(run_.methods[0].second.recall.at(1)));
    QCOMPARE(plain[8], std::string(""));  // ECE_r@1 of a method without variance
    const auto sigma = split(l[2]);
    QCOMPARE(sigma[0], std::string("\"sigma, \"\"quoted\"\"\""));
    QCOMPARE(
        sigma[8],
        csv_number(run_.methods[1].second.calibration.find({MetricSpec::Kind::Recall, 1})->ece));
    QCOMPARE(csv_number(0.1234567891234), std::string("0.123456789"));
    QCOMPARE(csv_number(std::nan("")), std::string(""));
  }

  // The experiment's tables over seeds: the same keys (with _sd), the same
  // number format, titles for people in Markdown.
  void experimentCsvIsTheSameDialect() {
    Table1SeedResult a, b;
    a.seed = 1;
    a.evaluated = run_;
    b.seed = 2;
    b.evaluated = run_;
    const auto l = lines(format_seed_table_csv({a, b}, "ablation"));
    QCOMPARE(l.size(), size_t(3));
    const auto header = split(l[0]);
    const std::vector<std::string> want{"method",
                                        "label",
                                        "seeds",
                                        "r@1",
                                        "r@1_sd",
                                        "ECE_r@1",
                                        "ECE_r@1_sd",
                                        "ECE_r@1_equal_mass",
                                        "ECE_r@1_equal_mass_sd",
                                        "cleaning_gain",
                                        "cleaning_gain_sd",
                                        "AUSE",
                                        "AUSE_sd",
                                        "u_spread",
                                        "u_spread_sd",
                                        "u_min",
                                        "u_min_sd",
                                        "u_max",
                                        "u_max_sd"};
    QCOMPARE(header, want);
    const auto plain = split(l[1]);
    QCOMPARE(plain[3], csv_number(run_.methods[0].second.recall.at(1)));
    QCOMPARE(plain[4], std::string("0"));  // two equal seeds
    QCOMPARE(plain[5], std::string(""));   // no variance
    // Table I's experiment table starts with Table I's keys, as stun eval's.
    const auto t1 = split(lines(format_seed_table_csv({a}, "table1"))[0]);
    QCOMPARE(t1[3], std::string("r@1"));
    QCOMPARE(t1[3 + 2 * 7], std::string("ECE_r@1"));
    QCOMPARE(t1[4], std::string("r@1_sd"));
    const std::string md = format_seed_table_markdown({a, b}, "ablation");
    QVERIFY(md.find("| ECE r@1 (equal-mass) |") != std::string::npos);
    QVERIFY(md.find("| u spread |") != std::string::npos);
  }

  void markdownBoldsTheBest() {
    const std::string md = format_table_markdown(rows());
    QVERIFY(md.find("| method | r@1/5/10 | mAP@1/5/10 | AP | ECE r@1/5/10 |") == 0);
    // Same descriptors: equal recall, both bold (ties are all best).
    char r1[16];
    std::snprintf(r1, sizeof r1, "**%.3f**", run_.methods[0].second.recall.at(1));
    size_t n = 0;
    for (size_t p = md.find(r1); p != std::string::npos; p = md.find(r1, p + 1)) ++n;
    QVERIFY(n >= 2);
    // One ECE only: no bold where there is nothing to compare.
    const std::string latex = format_table_latex(rows());
    QVERIFY(latex.find("ECE r@1/5/10 $\\downarrow$") != std::string::npos);
  }
};

QTEST_GUILESS_MAIN(TablesTest)
#include "tables_test.moc"
