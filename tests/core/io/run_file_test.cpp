// Run file (docs/formats.md "Run file"): round trip, partial loading, atomic
// writes, damaged and mis-shaped files, and readability from h5py.

#include <hdf5.h>

#include <QDir>
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QProcess>
#include <QRegularExpression>
#include <QTemporaryDir>
#include <QtTest>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "core/io/run_file.h"
#include "core/util/error.h"
#include "tests/support/expect_error.h"
#include "tests/support/sample_run.h"

using namespace stun;
using namespace stun::testing;
namespace fs = std::filesystem;

namespace {

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void write_bytes(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), std::streamsize(bytes.size()));
}

// --- Editing a written file with the HDF5 C API, to make damaged variants.

class H5Edit {
 public:
  explicit H5Edit(const fs::path& p) : id_(H5Fopen(p.c_str(), H5F_ACC_RDWR, H5P_DEFAULT)) {}
  ~H5Edit() {
    if (id_ >= 0) H5Fclose(id_);
  }
  H5Edit(const H5Edit&) = delete;
  H5Edit& operator=(const H5Edit&) = delete;
  bool ok() const { return id_ >= 0; }

  bool remove(const char* path) { return H5Ldelete(id_, path, H5P_DEFAULT) >= 0; }
  bool exists(const char* path) const { return H5Lexists(id_, path, H5P_DEFAULT) > 0; }
  bool remove_attr(const char* obj, const char* name) {
    return H5Adelete_by_name(id_, obj, name, H5P_DEFAULT) >= 0;
  }
  // Creates (or replaces) a dataset of the given memory type holding `data`.
  bool put(const char* path, hid_t type, const std::vector<hsize_t>& dims, const void* data) {
    if (H5Lexists(id_, path, H5P_DEFAULT) > 0 && !remove(path)) return false;
    hid_t space = H5Screate_simple(int(dims.size()), dims.data(), nullptr);
    hid_t ds = H5Dcreate2(id_, path, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    bool ok = ds >= 0 && H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) >= 0;
    if (ds >= 0) H5Dclose(ds);
    H5Sclose(space);
    return ok;
  }
  // Overwrites an existing int64 dataset's values.
  bool overwrite_i64(const char* path, const std::vector<int64_t>& values) {
    hid_t ds = H5Dopen2(id_, path, H5P_DEFAULT);
    bool ok = ds >= 0 &&
              H5Dwrite(ds, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) >= 0;
    if (ds >= 0) H5Dclose(ds);
    return ok;
  }
  bool set_int_attr(const char* obj, const char* name, int64_t value) {
    H5Adelete_by_name(id_, obj, name, H5P_DEFAULT);
    hid_t space = H5Screate(H5S_SCALAR);
    hid_t a = H5Acreate_by_name(id_, obj, name, H5T_STD_I64LE, space, H5P_DEFAULT, H5P_DEFAULT,
                                H5P_DEFAULT);
    bool ok = a >= 0 && H5Awrite(a, H5T_NATIVE_INT64, &value) >= 0;
    if (a >= 0) H5Aclose(a);
    H5Sclose(space);
    return ok;
  }
  bool set_text_attr(const char* obj, const char* name, const char* value) {
    H5Adelete_by_name(id_, obj, name, H5P_DEFAULT);
    hid_t type = H5Tcopy(H5T_C_S1);
    H5Tset_size(type, H5T_VARIABLE);
    hid_t space = H5Screate(H5S_SCALAR);
    hid_t a = H5Acreate_by_name(id_, obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    bool ok = a >= 0 && H5Awrite(a, type, &value) >= 0;
    if (a >= 0) H5Aclose(a);
    H5Sclose(space);
    H5Tclose(type);
    return ok;
  }

 private:
  hid_t id_;
};

// One way to break a valid make_run() run, and what validate_run must say.
struct RunMutation {
  const char* expected;
  void (*mutate)(RunFile&);
};

MethodRecord& teacher_of(RunFile& r) { return r.methods[0]; }
MethodRecord& stun_of(RunFile& r) { return r.methods[1]; }

const RunMutation kMutations[] = {
    {"/dataset/db_image has 39 names but /dataset/db_utm has 40 rows",
     [](RunFile& r) { r.dataset.db_images.pop_back(); }},
    {"/dataset/q_utm has shape 12x3, expected 12x2",
     [](RunFile& r) { r.dataset.utm_q = MatrixD(12, 3); }},
    {"/dataset/db_utm[3][1] is not finite",
     [](RunFile& r) { r.dataset.utm_db(3, 1) = std::nan(""); }},
    {"/dataset attribute 'radius_m' is -1, expected a positive number",
     [](RunFile& r) { r.radius_m = -1.0; }},
    {"/dataset attribute 'non_triv_pos_dist_sq_thr' is nan",
     [](RunFile& r) { r.dataset.non_triv_pos_dist_sq_thr = std::nan(""); }},
    {"/dataset/positives/offsets has 12 entries, expected 13 (Nq + 1)",
     [](RunFile& r) { r.positives.offsets.pop_back(); }},
    {"/dataset/positives/offsets decreases at query 1",
     [](RunFile& r) { r.positives.offsets[1] = r.positives.offsets.back() + 1; }},
    {"/dataset/positives/offsets[0] is 1, expected 0",
     [](RunFile& r) { r.positives.offsets[0] = 1; }},
    {"/dataset/positives/indices[0] = 40 (query 0) is out of range [0, 40)",
     [](RunFile& r) {
       r.positives.indices.insert(r.positives.indices.begin(), 40);
       for (size_t i = 1; i < r.positives.offsets.size(); ++i) ++r.positives.offsets[i];
     }},
    {"the positives of query 0 do not ascend",
     [](RunFile& r) {
       r.positives.offsets.assign(13, 2);
       r.positives.offsets[0] = 0;
       r.positives.indices = {5, 4};
     }},
    {"/methods/stun/q_mu has shape 12x8, expected 12x16",
     [](RunFile& r) { stun_of(r).q_mu = MatrixF(12, 8); }},
    {"/methods/stun/db_mu has shape 39x16, expected 40xD",
     [](RunFile& r) { stun_of(r).db_mu = MatrixF(39, 16); }},
    {"/methods/stun/q_sigma_sq has shape 12x4, expected 12x16",
     [](RunFile& r) { stun_of(r).q_sigma_sq = MatrixF(12, 4); }},
    {"/methods/stun/db_sigma_sq has shape 30x16, expected 40xDs",
     [](RunFile& r) { stun_of(r).db_sigma_sq = MatrixF(30, 16); }},
    {"/methods/teacher/db_sigma_sq has shape 40x3 but q_sigma_sq has no columns",
     [](RunFile& r) { teacher_of(r).db_sigma_sq = MatrixF(40, 3); }},
    {"/methods/stun/dists has shape 12x4, expected 12x5",
     [](RunFile& r) { stun_of(r).retrieval.dists = MatrixF(12, 4); }},
    {"/methods/stun/preds has shape 11x5, expected 12xK",
     [](RunFile& r) {
       stun_of(r).retrieval.preds = MatrixI64(11, 5);
       stun_of(r).retrieval.dists = MatrixF(11, 5);
     }},
    {"/methods/stun/preds has K = 41 columns but the database has 40 images",
     [](RunFile& r) {
       stun_of(r).retrieval.preds = MatrixI64(12, 41);
       stun_of(r).retrieval.dists = MatrixF(12, 41);
     }},
    {"/methods/stun/preds[2][3] = 40 is out of range [0, 40)",
     [](RunFile& r) { stun_of(r).retrieval.preds(2, 3) = 40; }},
    {"/methods/stun/preds[0][0] = -1 is out of range [0, 40)",
     [](RunFile& r) { stun_of(r).retrieval.preds(0, 0) = -1; }},
    {"/methods/teacher/dists[1][1] is NaN",
     [](RunFile& r) { teacher_of(r).retrieval.dists(1, 1) = std::nanf(""); }},
    {"/methods/stun/q_mu[4][0] is not finite",
     [](RunFile& r) { stun_of(r).q_mu(4, 0) = std::nanf(""); }},
    {"/methods/stun/q_sigma_sq[2][5] is -0.5: a variance cannot be negative",
     [](RunFile& r) { stun_of(r).q_sigma_sq(2, 5) = -0.5f; }},
    {"/methods/stun/db_sigma_sq[7][0] is -1e-06: a variance cannot be negative",
     [](RunFile& r) { stun_of(r).db_sigma_sq(7, 0) = -1e-6f; }},
    {"method 'stun' appears twice", [](RunFile& r) { teacher_of(r).name = "stun"; }},
    {"method name 'a/b' is empty, '.' or contains '/'",
     [](RunFile& r) { stun_of(r).name = "a/b"; }},
    {"method name '' is empty", [](RunFile& r) { stun_of(r).name = ""; }},
    {"/methods/stun: kind 'magic' is not one of", [](RunFile& r) { stun_of(r).kind = "magic"; }},
    {"/methods/stun/db_mu holds 3 values for shape 40x16",
     [](RunFile& r) { stun_of(r).db_mu.data.resize(3); }},
    {"/methods/stun: dim is 8 but the descriptors have D = 16",
     [](RunFile& r) { stun_of(r).dim = 8; }},
    {"/methods/stun: sigma_dim is 3 but the variances have Ds = 16",
     [](RunFile& r) { stun_of(r).sigma_dim = 3; }},
    {"/training/stun/loss has 3 values, expected 4 (as /training/stun/epoch)",
     [](RunFile& r) { r.training[0].series[1].second.pop_back(); }},
    {"/training/stun: series 'loss' appears twice",
     [](RunFile& r) { r.training[0].series[2].first = "loss"; }},
    {"training curves 'stun' appear twice", [](RunFile& r) { r.training[1].name = "stun"; }},
};

// How many HDF5 files and objects in them (groups, datasets, attributes) are
// open: zero between tests when nothing leaked, so no file stays open/locked.
int64_t open_hdf5_objects() { return int64_t(H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL)); }

// Python 3 with h5py, or an empty string. STUN_PYTHON overrides the search.
QString python_with_h5py() {
  QStringList candidates;
  if (qEnvironmentVariableIsSet("STUN_PYTHON")) candidates << qEnvironmentVariable("STUN_PYTHON");
  candidates << "python3"
             << "/usr/bin/python3";
  for (const QString& exe : candidates) {
    QProcess p;
    p.start(exe, {"-c", "import h5py, numpy"});
    if (p.waitForFinished(30000) && p.exitStatus() == QProcess::NormalExit && p.exitCode() == 0) {
      return exe;
    }
  }
  return {};
}

}  // namespace

class RunFileTest : public QObject {
  Q_OBJECT

 private:
  QTemporaryDir dir_;
  fs::path path(const char* name) const { return fs::path(dir_.path().toStdString()) / name; }

  // A fresh, valid run file to damage.
  fs::path fresh(const char* name) {
    fs::path p = path(name);
    write_run_file(p, make_run());
    return p;
  }

 private slots:
  void initTestCase() {
    QVERIFY(dir_.isValid());
    QVERIFY(H5open() >= 0);
  }

  // Every test, including the failing reads and writes, closes what it opens.
  void cleanup() { QCOMPARE(open_hdf5_objects(), int64_t(0)); }

  void roundTrip() {
    const RunFile run = make_run();
    const fs::path p = path("round_trip.h5");
    write_run_file(p, run);
    QVERIFY(is_run_file(p));
    const RunFile back = read_run_file(p);
    compare_runs(back, run, true);
    if (QTest::currentTestFailed()) return;
    // The order of RunFile::methods, not HDF5's alphabetical one.
    QCOMPARE(back.methods[0].name, std::string("teacher"));
    QCOMPARE(back.methods[1].name, std::string("stun"));
    QCOMPARE(back.training[0].series[3].first, std::string("sigma_sq_mean"));
    QVERIFY(back.find_method("stun") == &back.methods[1]);
    QVERIFY(back.find_method("missing") == nullptr);
    // Ds = 0 reads back as Ndb x 0 / Nq x 0.
    QCOMPARE(back.methods[0].db_sigma_sq.rows, run.dataset.num_db());
    QCOMPARE(back.methods[0].q_sigma_sq.rows, run.dataset.num_queries());
    QCOMPARE(back.methods[0].sigma_dim, int64_t(0));
    QCOMPARE(back.methods[1].sigma_dim, int64_t(16));
    // A read run writes again unchanged.
    const fs::path again = path("round_trip_again.h5");
    write_run_file(again, back);
    compare_runs(read_run_file(again), run, true);
  }

  void manyMethodsKeepTheirOrder() {
    RunFile run = make_run();
    const MethodRecord base = run.methods[0];
    run.methods.clear();
    for (const char* name : {"zeta", "Alpha", "mc_dropout", "äpfel", "beta", "pfe", "10", "2"}) {
      MethodRecord m = base;
      m.name = name;
      run.methods.push_back(m);
    }
    const fs::path p = path("order.h5");
    write_run_file(p, run);
    const RunFile back = read_run_file(p, {false});
    QCOMPARE(back.methods.size(), run.methods.size());
    for (size_t i = 0; i < run.methods.size(); ++i) {
      QCOMPARE(back.methods[i].name, run.methods[i].name);
    }
  }

  void readWithoutDescriptors() {
    const RunFile run = make_run();
    const fs::path p = path("shapes_only.h5");
    write_run_file(p, run);
    const RunFile back = read_run_file(p, RunReadOptions{false});
    compare_runs(back, run, false);
    QCOMPARE(back.methods[1].dim, int64_t(16));
    QCOMPARE(back.methods[1].sigma_dim, int64_t(16));
    QCOMPARE(back.methods[0].dim, int64_t(16));
    QCOMPARE(back.methods[0].sigma_dim, int64_t(0));
    // Such a run validates but cannot be written (it would lose data).
    validate_run(back, "shapes only");
    const fs::path out = path("shapes_only_written.h5");
    EXPECT_STUN_ERROR_AT(write_run_file(out, back), out.string(), "no descriptors loaded");
    QVERIFY(!fs::exists(out));
  }

  void writerFillsCreatedAndTool() {
    RunFile run = make_run();
    run.created.clear();
    run.tool.clear();
    const fs::path p = path("stamped.h5");
    write_run_file(p, run);
    const RunFile back = read_run_file(p, {false});
    QVERIFY2(QRegularExpression("^\\d{4}-\\d\\d-\\d\\dT\\d\\d:\\d\\d:\\d\\dZ$")
                 .match(QString::fromStdString(back.created))
                 .hasMatch(),
             back.created.c_str());
    QVERIFY2(back.tool.rfind("stun-studio ", 0) == 0, back.tool.c_str());
    QVERIFY(back.tool.size() > std::string("stun-studio ").size());
  }

  void emptyPositivesAndNoMethods() {
    RunFile run = make_run();
    run.methods.clear();
    run.training.clear();
    run.positives.offsets.assign(size_t(run.dataset.num_queries() + 1), 0);
    run.positives.indices.clear();
    const fs::path p = path("bare.h5");
    write_run_file(p, run);
    const RunFile back = read_run_file(p);
    QVERIFY(back.methods.empty());
    QVERIFY(back.training.empty());
    QCOMPARE(back.positives.offsets.size(), size_t(13));
    QVERIFY(back.positives.indices.empty());
  }

  void failedWriteLeavesOldFile() {
    QTemporaryDir sub;
    QVERIFY(sub.isValid());
    const fs::path p = fs::path(sub.path().toStdString()) / "run.h5";
    write_run_file(p, make_run());
    const std::string before = read_bytes(p);

    RunFile bad = make_run();
    bad.methods[1].q_mu = MatrixF(bad.dataset.num_queries() - 1, 16);
    EXPECT_STUN_ERROR_AT(write_run_file(p, bad), p.string(), "/methods/stun/q_mu");
    RunFile bad_text = make_run();
    bad_text.methods[0].notes = std::string("bad \xff\xfe utf-8");
    EXPECT_STUN_ERROR_AT(write_run_file(p, bad_text), p.string(), "not valid UTF-8");

    QCOMPARE(read_bytes(p), before);
    const QStringList entries =
        QDir(sub.path()).entryList(QDir::AllEntries | QDir::Hidden | QDir::NoDotAndDotDot);
    QCOMPARE(entries, QStringList{"run.h5"});
  }

  void validateRun_data() {
    QTest::addColumn<int>("mutation");
    for (size_t i = 0; i < std::size(kMutations); ++i) {
      QTest::newRow(kMutations[i].expected) << int(i);
    }
  }

  void validateRun() {
    QFETCH(int, mutation);
    RunFile run = make_run();
    validate_run(run, "sanity");
    kMutations[mutation].mutate(run);
    const std::string expected = kMutations[mutation].expected;
    EXPECT_STUN_ERROR_AT(validate_run(run, "my run"), "my run: ", expected);
    // The writer refuses the same run and leaves nothing behind.
    const fs::path p = path("invalid.h5");
    EXPECT_STUN_ERROR_AT(write_run_file(p, run), p.string(), expected);
    QVERIFY(!fs::exists(p));
  }

  void isRunFile() {
    QVERIFY(is_run_file(fresh("is_run.h5")));
    QVERIFY(!is_run_file(path("does_not_exist.h5")));
    QVERIFY(!is_run_file(fs::path(dir_.path().toStdString())));
    write_bytes(path("text.h5"), "hello, not hdf5");
    QVERIFY(!is_run_file(path("text.h5")));
    hid_t f = H5Fcreate(path("plain.h5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    QVERIFY(f >= 0);
    H5Fclose(f);
    QVERIFY(!is_run_file(path("plain.h5")));
  }

  void missingFile() {
    const fs::path p = path("nowhere.h5");
    EXPECT_STUN_ERROR_AT(read_run_file(p), p.string(), "cannot open");
  }

  void emptyFile() {
    const fs::path p = path("empty.h5");
    write_bytes(p, "");
    EXPECT_STUN_ERROR_AT(read_run_file(p), p.string(), "not an HDF5 file (or damaged)");
  }

  void randomBytes() {
    const fs::path p = path("random.h5");
    std::mt19937 rng(3);
    std::string bytes(20000, '\0');
    for (char& c : bytes) c = char(rng() & 0xFF);
    write_bytes(p, bytes);
    EXPECT_STUN_ERROR_AT(read_run_file(p), p.string(), "not an HDF5 file (or damaged)");
    QVERIFY(!is_run_file(p));
  }

  void truncatedFile() {
    const fs::path whole = fresh("whole.h5");
    const std::string bytes = read_bytes(whole);
    QVERIFY(bytes.size() > 10000);
    const fs::path p = path("half.h5");
    write_bytes(p, bytes.substr(0, bytes.size() / 2));
    EXPECT_STUN_ERROR_AT(read_run_file(p), p.string(), "damaged");
    QVERIFY(!is_run_file(p));
    // Any cut is an error, never a crash.
    for (double f : {0.001, 0.01, 0.1, 0.3, 0.7, 0.9, 0.99}) {
      write_bytes(p, bytes.substr(0, size_t(double(bytes.size()) * f)));
      EXPECT_STUN_ERROR_AT(read_run_file(p), p.string(), "");
      EXPECT_STUN_ERROR_AT(read_run_file(p, {false}), p.string(), "");
    }
    write_bytes(p, bytes.substr(0, bytes.size() - 1));
    EXPECT_STUN_ERROR_AT(read_run_file(p), p.string(), "damaged");
  }

  void hdf5WithoutFormat() {
    const fs::path p = path("no_format.h5");
    hid_t f = H5Fcreate(p.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    QVERIFY(f >= 0);
    H5Fclose(f);
    EXPECT_STUN_ERROR_AT(read_run_file(p), p.string(),
                         "not a STUN run file (attribute 'format' is missing)");
  }

  void wrongFormat() {
    const fs::path p = fresh("wrong_format.h5");
    {
      H5Edit e(p);
      QVERIFY(e.set_text_attr("/", "format", "something-else"));
    }
    EXPECT_STUN_ERROR_AT(read_run_file(p), p.string(), "attribute 'format' is 'something-else'");
    QVERIFY(!is_run_file(p));
  }

  void newerVersion() {
    const fs::path p = fresh("newer.h5");
    {
      H5Edit e(p);
      QVERIFY(e.set_int_attr("/", "version", 2));
    }
    EXPECT_STUN_ERROR_AT(read_run_file(p), p.string(), "version 2 is newer");
    QVERIFY(is_run_file(p));  // still a run file, only a newer one
  }

  void missingDataset_data() {
    QTest::addColumn<QString>("dataset");
    for (const char* d :
         {"/methods/stun/q_mu", "/methods/teacher/db_mu", "/methods/stun/preds",
          "/methods/teacher/dists", "/dataset/q_utm", "/dataset/db_image",
          "/dataset/positives/offsets", "/dataset/positives", "/methods", "/dataset"}) {
      QTest::newRow(d) << QString(d);
    }
  }

  void missingDataset() {
    QFETCH(QString, dataset);
    const std::string name = dataset.toStdString();
    const fs::path p = fresh("missing.h5");
    {
      H5Edit e(p);
      QVERIFY(e.remove(name.c_str()));
    }
    EXPECT_STUN_ERROR_AT(read_run_file(p), p.string(), name + " is missing");
    EXPECT_STUN_ERROR_AT(read_run_file(p, {false}), p.string(), name + " is missing");
  }

  // How the GUI and stun report open a run: no descriptors, the query
  // variances, and pfe_mls methods whole. Such a run cannot be written.
  void viewingOptionsLeaveDescriptorsInTheFile() {
    RunFile run = make_run();
    run.methods[0].kind = "pfe_mls";
    const fs::path p = path("viewing.h5");
    write_run_file(p, run);
    const RunFile v = read_run_file(p, viewing_options());
    const MethodRecord& stun = v.methods[1];
    QVERIFY(stun.db_mu.empty() && stun.q_mu.empty() && stun.db_sigma_sq.empty());
    QCOMPARE(stun.q_sigma_sq.data, run.methods[1].q_sigma_sq.data);
    QCOMPARE(stun.sigma_dim, int64_t(16));
    QCOMPARE(stun.retrieval.preds.data, run.methods[1].retrieval.preds.data);
    QCOMPARE(v.methods[0].q_mu.data, run.methods[0].q_mu.data);  // pfe_mls: whole
    QCOMPARE(v.methods[0].db_mu.data, run.methods[0].db_mu.data);
    EXPECT_STUN_ERROR(write_run_file(path("viewing_out.h5"), v), "viewing_out.h5",
                      "has no descriptors loaded");
    QVERIFY(!fs::exists(path("viewing_out.h5")));
  }

  // Database variances alone carry no per-query uncertainty: refused.
  void databaseVariancesAloneAreRefused() {
    const fs::path p = fresh("one_sigma.h5");
    {
      H5Edit e(p);
      QVERIFY(e.remove("/methods/stun/q_sigma_sq"));
    }
    EXPECT_STUN_ERROR_AT(read_run_file(p), p.string(), "/methods/stun/q_sigma_sq is missing");
    EXPECT_STUN_ERROR_AT(read_run_file(p, {false}), p.string(),
                         "/methods/stun/q_sigma_sq is missing");
    RunFile run = make_run();
    run.methods[1].q_sigma_sq = MatrixF(run.dataset.num_queries(), 0);
    run.methods[1].sigma_dim = 0;
    EXPECT_STUN_ERROR(validate_run(run, "mem"), "mem", "database variances need query variances");
  }

  // Query-only variances (what most evaluations have) write, read back and
  // keep their Ds; a file with them removed from the database side reads too.
  void queryOnlyVariances() {
    RunFile run = make_run();
    MethodRecord& stun = run.methods[1];
    stun.db_sigma_sq = MatrixF(run.dataset.num_db(), 0);
    const fs::path p = path("query_only.h5");
    write_run_file(p, run);
    {
      H5Edit e(p);
      QVERIFY(e.ok());
      QVERIFY(!e.exists("/methods/stun/db_sigma_sq"));  // never written
      QVERIFY(e.exists("/methods/stun/q_sigma_sq"));
    }
    const RunFile back = read_run_file(p);
    compare_runs(back, run, true);
    if (QTest::currentTestFailed()) return;
    QCOMPARE(back.methods[1].sigma_dim, int64_t(16));
    QCOMPARE(back.methods[1].q_sigma_sq.cols, int64_t(16));
    QCOMPARE(back.methods[1].db_sigma_sq.cols, int64_t(0));
    QCOMPARE(back.methods[1].db_sigma_sq.rows, run.dataset.num_db());
    QCOMPARE(read_run_file(p, {false}).methods[1].sigma_dim, int64_t(16));

    const fs::path cut = fresh("cut_db_sigma.h5");
    {
      H5Edit e(cut);
      QVERIFY(e.remove("/methods/stun/db_sigma_sq"));
    }
    QCOMPARE(read_run_file(cut).methods[1].q_sigma_sq.data, make_run().methods[1].q_sigma_sq.data);

    // Present database variances must still match the queries' Ds.
    const fs::path narrow = fresh("narrow_db_sigma.h5");
    {
      H5Edit e(narrow);
      std::vector<float> s(40, 1.f);
      QVERIFY(e.put("/methods/stun/db_sigma_sq", H5T_NATIVE_FLOAT, {40, 1}, s.data()));
    }
    EXPECT_STUN_ERROR_AT(read_run_file(narrow), narrow.string(),
                         "/methods/stun/db_sigma_sq has shape 40x1, expected 40x16 (Ds of "
                         "q_sigma_sq)");
  }

  void wrongShape() {
    const fs::path p = fresh("wrong_shape.h5");
    {
      H5Edit e(p);
      std::vector<int64_t> preds(50, 0);
      QVERIFY(e.put("/methods/stun/preds", H5T_NATIVE_INT64, {5, 10}, preds.data()));
    }
    EXPECT_STUN_ERROR_AT(read_run_file(p), p.string(),
                         "/methods/stun/preds has shape 5x10, expected 12xK");

    const fs::path p2 = fresh("wrong_shape_mu.h5");
    {
      H5Edit e(p2);
      std::vector<float> mu(12 * 8, 0.f);
      QVERIFY(e.put("/methods/stun/q_mu", H5T_NATIVE_FLOAT, {12, 8}, mu.data()));
    }
    EXPECT_STUN_ERROR_AT(read_run_file(p2, {false}), p2.string(),
                         "/methods/stun/q_mu has shape 12x8, expected 12x16");

    const fs::path p3 = fresh("wrong_rank.h5");
    {
      H5Edit e(p3);
      std::vector<double> utm(40, 0.0);
      QVERIFY(e.put("/dataset/db_utm", H5T_NATIVE_DOUBLE, {40}, utm.data()));
    }
    EXPECT_STUN_ERROR_AT(read_run_file(p3), p3.string(),
                         "/dataset/db_utm has shape 40, expected 40x2");

    const fs::path p4 = fresh("wrong_offsets.h5");
    {
      H5Edit e(p4);
      std::vector<int64_t> offsets(5, 0);
      QVERIFY(e.put("/dataset/positives/offsets", H5T_NATIVE_INT64, {5}, offsets.data()));
    }
    EXPECT_STUN_ERROR_AT(read_run_file(p4), p4.string(),
                         "/dataset/positives/offsets has shape 5, expected 13 (Nq + 1)");
  }

  void wrongType() {
    const fs::path p = fresh("wrong_type.h5");
    {
      H5Edit e(p);
      std::vector<int64_t> utm(80, 1);
      QVERIFY(e.put("/dataset/db_utm", H5T_NATIVE_INT64, {40, 2}, utm.data()));
    }
    EXPECT_STUN_ERROR_AT(read_run_file(p), p.string(),
                         "/dataset/db_utm has type integer, expected float");

    const fs::path p2 = fresh("wrong_type_preds.h5");
    {
      H5Edit e(p2);
      std::vector<float> preds(60, 1.f);
      QVERIFY(e.put("/methods/teacher/preds", H5T_NATIVE_FLOAT, {12, 5}, preds.data()));
    }
    EXPECT_STUN_ERROR_AT(read_run_file(p2), p2.string(),
                         "/methods/teacher/preds has type float, expected integer");

    const fs::path p3 = fresh("wrong_type_attr.h5");
    {
      H5Edit e(p3);
      QVERIFY(e.set_text_attr("/dataset", "radius_m", "ten"));
    }
    EXPECT_STUN_ERROR_AT(read_run_file(p3), p3.string(),
                         "attribute 'radius_m' of /dataset is not a number");
  }

  void notAGroup() {
    const fs::path p = fresh("not_group.h5");
    {
      H5Edit e(p);
      std::vector<int64_t> v(3, 0);
      QVERIFY(e.put("/methods/bogus", H5T_NATIVE_INT64, {3}, v.data()));
    }
    EXPECT_STUN_ERROR_AT(read_run_file(p), p.string(), "/methods/bogus is not a group");
  }

  void predsOutOfRange() {
    const fs::path p = fresh("preds_range.h5");
    {
      H5Edit e(p);
      RunFile run = make_run();
      std::vector<int64_t> preds = run.methods[1].retrieval.preds.data.to_vector();
      preds[2 * 5 + 3] = 40;
      QVERIFY(e.overwrite_i64("/methods/stun/preds", preds));
    }
    EXPECT_STUN_ERROR_AT(read_run_file(p, {false}), p.string(),
                         "/methods/stun/preds[2][3] = 40 is out of range [0, 40)");
  }

  void positivesInconsistent() {
    const fs::path p = fresh("csr.h5");
    const RunFile run = make_run();
    {
      H5Edit e(p);
      std::vector<int64_t> offsets = run.positives.offsets;
      offsets.back() += 1;  // points past the end of indices
      QVERIFY(e.overwrite_i64("/dataset/positives/offsets", offsets));
    }
    EXPECT_STUN_ERROR_AT(read_run_file(p), p.string(), "/dataset/positives/offsets ends at");

    const fs::path p2 = fresh("csr_range.h5");
    {
      H5Edit e(p2);
      std::vector<int64_t> indices = run.positives.indices;
      QVERIFY(!indices.empty());
      indices.back() = 1000;
      QVERIFY(e.overwrite_i64("/dataset/positives/indices", indices));
    }
    EXPECT_STUN_ERROR_AT(read_run_file(p2), p2.string(), "is out of range [0, 40)");
  }

  void attributes() {
    // radius_m is required ...
    const fs::path p = fresh("no_radius.h5");
    {
      H5Edit e(p);
      QVERIFY(e.remove_attr("/dataset", "radius_m"));
    }
    EXPECT_STUN_ERROR_AT(read_run_file(p), p.string(),
                         "attribute 'radius_m' of /dataset is missing");
    // ... pos_dist_sq_thr is derived from pos_dist_thr when absent ...
    const fs::path p2 = fresh("no_sq_thr.h5");
    {
      H5Edit e(p2);
      QVERIFY(e.remove_attr("/dataset", "pos_dist_sq_thr"));
      QVERIFY(e.remove_attr("/methods/teacher", "order"));  // no order: listed last
      QVERIFY(e.remove_attr("/methods/teacher", "kind"));   // no kind: external
    }
    const RunFile back = read_run_file(p2, {false});
    QCOMPARE(back.dataset.pos_dist_sq_thr, 625.0);
    QCOMPARE(back.methods.size(), size_t(2));
    QCOMPARE(back.methods[0].name, std::string("stun"));
    QCOMPARE(back.methods[1].name, std::string("teacher"));
    QCOMPARE(back.methods[1].kind, std::string("external"));
    // ... and version is required.
    const fs::path p3 = fresh("no_version.h5");
    {
      H5Edit e(p3);
      QVERIFY(e.remove_attr("/", "version"));
    }
    EXPECT_STUN_ERROR_AT(read_run_file(p3), p3.string(), "attribute 'version' is missing");
  }

  void readableFromH5py() {
    const QString python = python_with_h5py();
    if (python.isEmpty()) QSKIP("python3 with h5py is not available");
    const RunFile run = make_run();
    const fs::path p = path("for_python.h5");
    write_run_file(p, run);
    const char* script = R"PY(
import json, sys, h5py
f = h5py.File(sys.argv[1], "r")
m = f["methods"]
d = f["dataset"]
print(json.dumps({
    "format": f.attrs["format"],
    "version": int(f.attrs["version"]),
    "name": d.attrs["name"],
    "radius_m": float(d.attrs["radius_m"]),
    "db_image0": d["db_image"].asstr()[0],
    "q_utm_shape": list(d["q_utm"].shape),
    "db_mu_shape": list(m["stun/db_mu"].shape),
    "db_mu_dtype": str(m["stun/db_mu"].dtype),
    "q_sigma_shape": list(m["stun/q_sigma_sq"].shape),
    "teacher_has_sigma": "db_sigma_sq" in m["teacher"],
    "preds_dtype": str(m["stun/preds"].dtype),
    "value": float(m["stun/db_mu"][1, 2]),
    "pred": int(m["stun/preds"][3, 1]),
    "offsets_len": len(d["positives/offsets"]),
    "listed": list(m.keys()),
    "by_order": sorted(m.keys(), key=lambda n: int(m[n].attrs["order"])),
    "notes": m["stun"].attrs["notes"],
    "series": list(f["training/stun"].keys()),
}))
)PY";
    QProcess proc;
    proc.start(python, {"-c", script, QString::fromStdString(p.string())});
    QVERIFY(proc.waitForFinished(60000));
    QVERIFY2(proc.exitCode() == 0, proc.readAllStandardError().constData());
    QJsonParseError err;
    const QJsonObject o = QJsonDocument::fromJson(proc.readAllStandardOutput(), &err).object();
    QVERIFY2(err.error == QJsonParseError::NoError, qPrintable(err.errorString()));
    QCOMPARE(o["format"].toString(), QString("stun-run"));
    QCOMPARE(o["version"].toInt(), 1);
    QCOMPARE(o["name"].toString(), QString::fromStdString(run.dataset.name));
    QCOMPARE(o["radius_m"].toDouble(), 10.0);
    QCOMPARE(o["db_image0"].toString(), QString::fromStdString(run.dataset.db_images[0]));
    QCOMPARE(o["q_utm_shape"].toArray(), (QJsonArray{12, 2}));
    QCOMPARE(o["db_mu_shape"].toArray(), (QJsonArray{40, 16}));
    QCOMPARE(o["db_mu_dtype"].toString(), QString("float32"));
    QCOMPARE(o["q_sigma_shape"].toArray(), (QJsonArray{12, 16}));
    QCOMPARE(o["teacher_has_sigma"].toBool(), false);
    QCOMPARE(o["preds_dtype"].toString(), QString("int64"));
    QCOMPARE(o["value"].toDouble(), double(run.methods[1].db_mu(1, 2)));
    QCOMPARE(int64_t(o["pred"].toInteger()), run.methods[1].retrieval.preds(3, 1));
    QCOMPARE(o["offsets_len"].toInt(), 13);
    // Creation order is tracked, so h5py lists methods as written.
    QCOMPARE(o["listed"].toArray(), (QJsonArray{"teacher", "stun"}));
    QCOMPARE(o["by_order"].toArray(), (QJsonArray{"teacher", "stun"}));
    QCOMPARE(o["notes"].toString(), QString::fromStdString(run.methods[1].notes));
    QCOMPARE(o["series"].toArray(), (QJsonArray{"epoch", "loss", "recall@1", "sigma_sq_mean"}));
  }

  void rootsAreStoredAbsoluteAndFoundBesideTheRun() {
    const fs::path a = path("roots_a"), b = path("roots_b");
    fs::create_directories(a / "images" / "db");
    fs::create_directories(a / "images" / "q");
    RunFile run = make_run();
    run.dataset.db_root = "images/db";  // relative to the working folder, as a user types it
    run.dataset.q_root = (a / "images" / "q").string();
    const QString before = QDir::currentPath();
    QVERIFY(QDir::setCurrent(QString::fromStdString(a.string())));
    write_run_file(a / "run.h5", run);
    QVERIFY(QDir::setCurrent(before));
    // Read from another working folder: the roots are absolute.
    RunFile back = read_run_file(a / "run.h5");
    QCOMPARE(back.dataset.db_root, (a / "images" / "db").lexically_normal().string());
    QCOMPARE(back.dataset.q_root, (a / "images" / "q").lexically_normal().string());
    // Moved together with its images, the run finds them beside itself.
    fs::rename(a, b);
    back = read_run_file(b / "run.h5");
    QCOMPARE(back.dataset.db_root, (b / "images" / "db").lexically_normal().string());
    QCOMPARE(back.dataset.q_root, (b / "images" / "q").lexically_normal().string());
  }

  void imageNamesOutsideTheirRootAreRefused() {
    QCOMPARE(image_name_problem("000/a.jpg"), std::string());
    QCOMPARE(image_name_problem("a/../b.jpg"), std::string());
    QCOMPARE(image_name_problem("../../x.jpg"), std::string("leaves its root with '..'"));
    QCOMPARE(image_name_problem("a/../../x.jpg"), std::string("leaves its root with '..'"));
    QCOMPARE(image_name_problem("/etc/shadow"), std::string("is an absolute path"));
    QCOMPARE(image_name_problem(""), std::string("is empty"));
    QVERIFY(dataset_image_path("/data/db", "/etc/shadow").empty());
    QVERIFY(dataset_image_path("/data/db", "../../etc/shadow").empty());
    QCOMPARE(dataset_image_path("/data/db", "000/a.jpg"), fs::path("/data/db/000/a.jpg"));

    RunFile run = make_run();
    run.dataset.q_images[2] = "/etc/shadow";
    const fs::path p = path("outside_root.h5");
    EXPECT_STUN_ERROR(write_run_file(p, run), p.string(), "query image 3 '/etc/shadow'");
    set_allow_outside_root(true);
    write_run_file(p, run);
    QCOMPARE(dataset_image_path("/data/q", "/etc/shadow"), fs::path("/etc/shadow"));
    set_allow_outside_root(false);
    EXPECT_STUN_ERROR(read_run_file(p), p.string(), "--allow-outside-root");
    set_allow_outside_root(true);
    QCOMPARE(read_run_file(p).dataset.q_images[2], std::string("/etc/shadow"));
    set_allow_outside_root(false);
  }

  void externalLinksAreRefused() {
    const QString python = python_with_h5py();
    if (python.isEmpty()) QSKIP("python3 with h5py is not available");
    const fs::path p = fresh("external_link.h5");
    const char* script = R"PY(
import sys, os, h5py, numpy as np
other = os.path.join(os.path.dirname(sys.argv[1]), "elsewhere.h5")
with h5py.File(other, "w") as f:
    f["q_utm"] = np.zeros((12, 2))
with h5py.File(sys.argv[1], "r+") as f:
    del f["dataset/q_utm"]
    f["dataset/q_utm"] = h5py.ExternalLink(other, "/q_utm")
)PY";
    QProcess proc;
    proc.start(python, {"-c", script, QString::fromStdString(p.string())});
    QVERIFY(proc.waitForFinished(60000));
    QVERIFY2(proc.exitCode() == 0, proc.readAllStandardError().constData());
    EXPECT_STUN_ERROR(read_run_file(p), p.string(), "/dataset/q_utm is an HDF5 external link");
  }

  void readsFileWrittenByH5py() {
    // Another tool's run file: fixed-length byte strings, float64
    // descriptors, int32 indices, no order attributes, no /training.
    const QString python = python_with_h5py();
    if (python.isEmpty()) QSKIP("python3 with h5py is not available");
    const fs::path p = path("from_python.h5");
    const char* script = R"PY(
import sys, h5py, numpy as np
with h5py.File(sys.argv[1], "w") as f:
    f.attrs["format"] = "stun-run"
    f.attrs["version"] = 1
    d = f.create_group("dataset")
    d.attrs["name"] = "tokyo247"
    d.attrs["split"] = np.bytes_(b"test")
    d.attrs["radius_m"] = 25
    d.attrs["pos_dist_thr"] = 25.0
    d.attrs["non_triv_pos_dist_sq_thr"] = 100.0
    d["db_image"] = np.array([b"a.jpg", b"bb.jpg", b"ccc.jpg"], dtype="S8")
    d["db_utm"] = np.arange(6, dtype=np.float64).reshape(3, 2)
    d.create_dataset("q_image", data=["q\u00e9.jpg", "r.jpg"], dtype=h5py.string_dtype())
    d["q_utm"] = np.zeros((2, 2), dtype=np.float32)
    p = d.create_group("positives")
    p["offsets"] = np.array([0, 1, 3], dtype=np.int32)
    p["indices"] = np.array([2, 0, 1], dtype=np.int32)
    m = f.create_group("methods")
    for name, dim in (("zz_netvlad", 4), ("cosplace", 3)):
        g = m.create_group(name)
        g.attrs["kind"] = "external"
        g["db_mu"] = np.full((3, dim), 0.5, dtype=np.float64)
        g["q_mu"] = np.full((2, dim), -0.25, dtype=np.float64)
        g["preds"] = np.array([[2, 0], [1, 2]], dtype=np.int32)
        g.create_dataset("dists", data=np.array([[0.1, 0.2], [0.3, 0.4]]), chunks=(1, 2),
                         compression="gzip")
)PY";
    QProcess proc;
    proc.start(python, {"-c", script, QString::fromStdString(p.string())});
    QVERIFY(proc.waitForFinished(60000));
    QVERIFY2(proc.exitCode() == 0, proc.readAllStandardError().constData());
    QVERIFY(is_run_file(p));
    const RunFile run = read_run_file(p);
    QCOMPARE(run.dataset.name, std::string("tokyo247"));
    QCOMPARE(run.dataset.split, std::string("test"));
    QCOMPARE(run.radius_m, 25.0);
    QCOMPARE(run.dataset.pos_dist_sq_thr, 625.0);
    QVERIFY((run.dataset.db_images == std::vector<std::string>{"a.jpg", "bb.jpg", "ccc.jpg"}));
    QVERIFY((run.dataset.q_images == std::vector<std::string>{"q\xc3\xa9.jpg", "r.jpg"}));
    QCOMPARE(run.dataset.utm_db(2, 1), 5.0);
    QVERIFY((run.positives.indices == std::vector<int64_t>{2, 0, 1}));
    QCOMPARE(run.methods.size(), size_t(2));
    // Without order attributes or tracked creation order: alphabetical.
    QCOMPARE(run.methods[0].name, std::string("cosplace"));
    QCOMPARE(run.methods[0].dim, int64_t(3));
    QCOMPARE(run.methods[1].dim, int64_t(4));
    QCOMPARE(run.methods[1].q_mu(1, 3), -0.25f);
    QCOMPARE(run.methods[1].retrieval.preds(1, 0), int64_t(1));
    QCOMPARE(run.methods[1].retrieval.dists(1, 1), 0.4f);
    QVERIFY(run.training.empty());
  }
};

QTEST_APPLESS_MAIN(RunFileTest)
#include "run_file_test.moc"
