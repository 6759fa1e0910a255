// The released STUN evaluation's result pickle (core/jobs/stun_pickle.h and
// core/torchio/numpy_pickle.h), on files written by the peer's own code
// path: tests/python/stun_pickle_writer.py culls the queries, ranks them
// as faiss does and pickle.dumps the nine objects, with protocols 2 to 5,
// NumPy 2's module names and a Fortran-order array. The import reproduces
// the pickle's ranking and the numbers of the same descriptors evaluated
// here; a wrong structure file, a truncated or mutated pickle, a refused
// global and a non-array object give messages naming the file and the
// problem, never a crash.

#include <QProcess>
#include <QTemporaryDir>
#include <QtTest>

#include <filesystem>
#include <fstream>
#include <random>

#include "core/eval/random_benchmark.h"
#include "core/io/npy.h"
#include "core/io/structure_file.h"
#include "core/jobs/evaluate_run.h"
#include "core/jobs/stun_pickle.h"
#include "core/torchio/numpy_pickle.h"
#include "tests/support/expect_error.h"
#include "tests/support/tiny_city.h"

using namespace stun;
namespace fs = std::filesystem;

namespace {

std::string python() {
  const QString env = qEnvironmentVariable("STUN_PYTHON");
  return env.isEmpty() ? "/usr/bin/python3" : env.toStdString();
}

std::vector<char> slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

void spit(const fs::path& p, const std::vector<char>& bytes) {
  std::ofstream out(p, std::ios::binary);
  out.write(bytes.data(), std::streamsize(bytes.size()));
}

}  // namespace

class StunPickleTest : public QObject {
  Q_OBJECT
  QTemporaryDir dir_;
  fs::path root_, test_mat_, train_mat_;
  PlaceDataset test_;
  MatrixF db_mu_, q_mu_, db_var_, q_var_;

  fs::path path(const std::string& name) const { return root_ / name; }

  // Runs the writer; returns its stdout, fails the test on an error.
  bool write_pickle(const std::string& out, const QStringList& extra = {}) {
    QProcess p;
    QStringList args{qEnvironmentVariable("STUN_TEST_SOURCE_DIR") + "/python/stun_pickle_writer.py",
                     QString::fromStdString(test_mat_.string()),
                     QString::fromStdString(path("db_mu.npy").string()),
                     QString::fromStdString(path("q_mu.npy").string()),
                     QString::fromStdString(path("db_var.npy").string()),
                     QString::fromStdString(path("q_var.npy").string()),
                     QString::fromStdString(path(out).string())};
    args << extra;
    p.start(QString::fromStdString(python()), args);
    if (!p.waitForFinished(120000) || p.exitCode() != 0) {
      qWarning("%s", p.readAllStandardError().constData());
      return false;
    }
    return true;
  }

 private Q_SLOTS:
  void initTestCase() {
    QVERIFY(dir_.isValid());
    root_ = dir_.path().toStdString();
    test_mat_ = testing::make_tiny_city(root_ / "city");
    train_mat_ =
        test_mat_.parent_path() / test_mat_.filename().string().replace(
                                      test_mat_.filename().string().find("test"), 4, "train");
    QVERIFY(fs::exists(train_mat_));
    // The test split with three queries moved 5 km away: they have no
    // positive, so the pickle culls them and the import maps the rest back.
    test_ = testing::tiny_city_split(root_ / "city", "test");
    for (int64_t q : {int64_t(1), int64_t(4), test_.num_queries() - 1}) test_.utm_q(q, 0) += 5000.0;
    test_mat_ = root_ / "city" / "structure" / "moved_test.mat";
    write_structure_file(test_mat_, test_);
    RandomBenchmarkSpec spec;
    spec.num_db = test_.num_db();
    spec.num_queries = test_.num_queries();
    spec.dim = 16;
    const RandomBenchmark b = make_random_benchmark(spec);
    db_mu_ = b.db_mu;
    q_mu_ = b.q_mu;
    db_var_ = b.db_sigma_sq;
    q_var_ = b.q_sigma_sq;
    write_npy(path("db_mu.npy"), db_mu_);
    write_npy(path("q_mu.npy"), q_mu_);
    write_npy(path("db_var.npy"), db_var_);
    write_npy(path("q_var.npy"), q_var_);
  }

  void everyProtocolAndNumpyNaming_data() {
    QTest::addColumn<QStringList>("args");
    QTest::newRow("protocol 5 (HIGHEST)") << QStringList{};
    QTest::newRow("protocol 4") << QStringList{"--protocol", "4"};
    QTest::newRow("protocol 3") << QStringList{"--protocol", "3"};
    QTest::newRow("protocol 2") << QStringList{"--protocol", "2"};
    QTest::newRow("NumPy 2 names") << QStringList{"--numpy2-names"};
    QTest::newRow("NumPy 2 names, protocol 2") << QStringList{"--numpy2-names", "--protocol", "2"};
    QTest::newRow("Fortran order") << QStringList{"--fortran"};
  }
  void everyProtocolAndNumpyNaming() {
    QFETCH(QStringList, args);
    QVERIFY(write_pickle("r.pickle", args));
    const StunPickle p = read_stun_pickle(path("r.pickle"));
    QCOMPARE(p.mu_db.data, db_mu_.data);
    QCOMPARE(p.whole_var.rows, test_.num_db() + test_.num_queries());
    StunPickleImport im;
    im.name = "released";
    const RunFile run = import_stun_pickle(path("r.pickle"), test_mat_, "", "", im);
    const MethodRecord& m = run.methods.front();
    QCOMPARE(p.mu_q.rows, test_.num_queries() - 3);  // three culled
    QCOMPARE(m.name, std::string("released"));
    QCOMPARE(m.q_mu.data, q_mu_.data);
    QCOMPARE(m.q_sigma_sq.data, q_var_.data);
    QCOMPARE(m.db_sigma_sq.data, db_var_.data);
    QVERIFY2(im.notes.empty(), im.notes.empty() ? "" : im.notes.front().c_str());
    // The same descriptors evaluated here: the same ranking and numbers.
    std::vector<MethodDescriptors> md(1);
    md[0].name = "released";
    md[0].db_mu = db_mu_;
    md[0].q_mu = q_mu_;
    md[0].db_sigma_sq = db_var_;
    md[0].q_sigma_sq = q_var_;
    const RunFile here = build_run(test_, md, test_.stun_radius(), 10);
    QCOMPARE(m.retrieval.preds.data, here.methods.front().retrieval.preds.data);
    const EvaluatedRun a = evaluate_run(run), b = evaluate_run(here);
    QCOMPARE(a.methods.front().second.recall.at(1), b.methods.front().second.recall.at(1));
    QCOMPARE(a.methods.front().second.calibration.find({MetricSpec::Kind::Recall, 1})->ece,
             b.methods.front().second.calibration.find({MetricSpec::Kind::Recall, 1})->ece);
  }

  void wrongStructureFileIsNamed() {
    QVERIFY(write_pickle("r.pickle"));
    StunPickleImport im;
    EXPECT_STUN_ERROR(import_stun_pickle(path("r.pickle"), train_mat_, "", "", im),
                      train_mat_.string(), "a different split");
  }

  // Same counts, other positions: the tiny city's train split has as many
  // images as its test split, and every query has a positive in both, so
  // only the positives tell them apart.
  void sameSizedOtherSplitIsRefused() {
    const PlaceDataset train = read_structure_file(train_mat_);
    QCOMPARE(train.num_db(), test_.num_db());
    const fs::path orig = root_ / "city" / "structure" / "synthcity_test.mat";
    const fs::path keep = test_mat_;
    test_mat_ = orig;
    const bool written = write_pickle("orig.pickle");
    test_mat_ = keep;
    QVERIFY(written);
    StunPickleImport im;
    QVERIFY(import_stun_pickle(path("orig.pickle"), orig, "", "", im).methods.size() == 1);
    if (train.num_queries() != read_structure_file(orig).num_queries())
      QSKIP("the tiny city's splits differ in query count");
    EXPECT_STUN_ERROR(import_stun_pickle(path("orig.pickle"), train_mat_, "", "", im),
                      train_mat_.string(), "positives (gt) differ");
  }

  void truncatedAndMutatedPicklesFailCleanly() {
    QVERIFY(write_pickle("r.pickle"));
    const std::vector<char> good = slurp(path("r.pickle"));
    for (size_t cut : {size_t(1), size_t(40), good.size() / 3, good.size() / 2, good.size() - 1}) {
      spit(path("cut.pickle"), std::vector<char>(good.begin(), good.begin() + std::ptrdiff_t(cut)));
      EXPECT_STUN_ERROR(read_stun_pickle(path("cut.pickle")), path("cut.pickle").string(), "");
    }
    // Mutants: any outcome but a crash; an error always names the file.
    std::mt19937 rng(11);
    int errors = 0;
    for (int k = 0; k < 150; ++k) {
      std::vector<char> bad = good;
      std::uniform_int_distribution<size_t> at(0, bad.size() - 1);
      for (int f = 0; f < 4; ++f) bad[at(rng)] = char(rng());
      spit(path("mutant.pickle"), bad);
      try {
        read_stun_pickle(path("mutant.pickle"));
      } catch (const StunError& e) {
        QVERIFY2(std::string(e.what()).find("mutant.pickle") != std::string::npos, e.what());
        ++errors;
      }
    }
    QVERIFY(errors > 0);
  }

  void refusedGlobalsAndWrongObjects() {
    QVERIFY(write_pickle("evil.pickle", {"--evil"}));
    EXPECT_STUN_ERROR(read_pickle_stream(path("evil.pickle")), "evil.pickle",
                      "refused global 'posix.system'");
    QVERIFY(write_pickle("evil2.pickle", {"--evil", "--protocol", "2"}));
    EXPECT_STUN_ERROR(read_pickle_stream(path("evil2.pickle")), "pickle 1",
                      "refused global 'posix.system'");
    QVERIFY(write_pickle("dict.pickle", {"--dict-first"}));
    EXPECT_STUN_ERROR(read_stun_pickle(path("dict.pickle")), "object 1 (mu_q)",
                      "not a numpy array");
    // Too few objects: the first three only.
    const std::vector<PickledObject> all = read_pickle_stream(path("dict.pickle"));
    QCOMPARE(all.size(), size_t(9));
    QVERIFY(all[6].is_array && all[6].array.is_object());
    QCOMPARE(all[6].array.objects.front().dtype, std::string("<i8"));
    spit(path("empty.pickle"), {});
    EXPECT_STUN_ERROR(read_stun_pickle(path("empty.pickle")), "empty.pickle", "empty");
    spit(path("text.pickle"), {'h', 'i', '\n'});
    EXPECT_STUN_ERROR(read_stun_pickle(path("text.pickle")), "text.pickle", "PROTO");
    QVERIFY(!looks_like_pickle(path("text.pickle")));
    QVERIFY(looks_like_pickle(path("dict.pickle")));
  }
};

QTEST_GUILESS_MAIN(StunPickleTest)
#include "stun_pickle_test.moc"
