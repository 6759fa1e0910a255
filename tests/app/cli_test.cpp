// The `stun` executable as a user runs it: help, eval from .npy files, from a
// structure file and from a run file, info, and every kind of bad input
// giving a message that names the file, a non-zero exit and no output file.

#include <QDir>
#include <QFileInfo>
#include <QJsonArray>
#include <QJsonDocument>
#include <QJsonObject>
#include <QProcess>
#include <QTemporaryDir>
#include <QtTest>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "core/eval/random_benchmark.h"
#include "core/io/npy.h"
#include "core/io/structure_file.h"
#include "core/jobs/evaluate_run.h"

using namespace stun;

namespace {

struct Result {
  int code = -1;
  QString out, err;
};

Result run_stun(const QStringList& args, int timeout_ms = 120000) {
  QProcess p;
  p.start(qEnvironmentVariable("STUN_BINARY"), args);
  if (!p.waitForFinished(timeout_ms)) {
    p.kill();
    p.waitForFinished();
    return {-2, {}, "timed out after " + QString::number(timeout_ms / 1000) + " s"};
  }
  return {p.exitStatus() == QProcess::NormalExit ? p.exitCode() : -1,
          QString::fromUtf8(p.readAllStandardOutput()),
          QString::fromUtf8(p.readAllStandardError())};
}

QJsonObject read_json(const QString& path) {
  QFile f(path);
  if (!f.open(QIODevice::ReadOnly)) return {};
  return QJsonDocument::fromJson(f.readAll()).object();
}

}  // namespace

class CliTest : public QObject {
  Q_OBJECT
  QTemporaryDir dir_;
  RandomBenchmark data_;

  QString path(const QString& name) const { return dir_.path() + "/" + name; }
  std::string spath(const QString& name) const { return path(name).toStdString(); }

  // The random benchmark's positions as a split with image names.
  PlaceDataset city_dataset() const {
    PlaceDataset d;
    d.name = "city";
    d.split = "test";
    d.utm_db = data_.utm_db;
    d.utm_q = data_.utm_q;
    for (int i = 0; i < 600; ++i) d.db_images.push_back("db/" + std::to_string(i) + ".jpg");
    for (int i = 0; i < 300; ++i) d.q_images.push_back("q/" + std::to_string(i) + ".jpg");
    return d;
  }

 private slots:
  void initTestCase() {
    QVERIFY(dir_.isValid());
    QVERIFY2(!qEnvironmentVariable("STUN_BINARY").isEmpty(), "STUN_BINARY not set");
    RandomBenchmarkSpec spec;
    spec.num_db = 600;
    spec.num_queries = 300;
    spec.dim = 32;
    spec.num_clusters = 4;
    data_ = make_random_benchmark(spec);
    write_npy(spath("db.npy"), data_.db_mu);
    write_npy(spath("q.npy"), data_.q_mu);
    write_npy(spath("q_var.npy"), data_.q_sigma_sq);
    write_npy(spath("db_var.npy"), data_.db_sigma_sq);
    write_npy(spath("db_utm.npy"), data_.utm_db);
    write_npy(spath("q_utm.npy"), data_.utm_q);
  }

  void help() {
    Result r = run_stun({"--help"});
    QCOMPARE(r.code, 0);
    for (const char* c : {"eval", "info", "bench", "demo"}) QVERIFY(r.out.contains(c));
    r = run_stun({"eval", "--help"});
    QCOMPARE(r.code, 0);
    QVERIFY(r.out.contains("--db-mu"));
    QVERIFY(r.out.contains("--threads"));
    r = run_stun({"frobnicate"});
    QVERIFY(r.code != 0);
    QVERIFY(r.err.contains("unknown command 'frobnicate'"));
    r = run_stun({"eval", "--no-such-option"});
    QVERIFY(r.code != 0);
    QVERIFY(r.err.contains("--no-such-option"));
    // Options are typed, with their defaults in the help and their ranges and
    // choices checked while parsing, naming the option; globals go anywhere.
    r = run_stun({"train-teacher", "--help"});
    QCOMPARE(r.code, 0);
    QVERIFY2(r.out.contains("(default: cpu)") && r.out.contains("(required)"), qPrintable(r.out));
    r = run_stun(
        {"train-baseline", "--method", "btl", "--data", "d", "--out", "o", "--dropout", "1.5"});
    QCOMPARE(r.code, 1);
    QVERIFY2(r.err.contains("--dropout") && r.err.contains("1.5"), qPrintable(r.err));
    r = run_stun({"train-teacher", "--data", "d", "--out", "o", "--loss", "hinge"});
    QCOMPARE(r.code, 1);
    QVERIFY2(r.err.contains("--loss") && r.err.contains("quadruplet"), qPrintable(r.err));
    r = run_stun({"train-teacher", "--out", "o"});
    QCOMPARE(r.code, 1);
    QVERIFY2(r.err.contains("--data"), qPrintable(r.err));
    r = run_stun({"eval", "--bins", "010", "--threads", "0"});
    QCOMPARE(r.code, 1);
    QVERIFY2(r.err.contains("--threads"), qPrintable(r.err));
  }

  // `stun help COMMAND` is `stun COMMAND --help`, for a light command, one
  // stun-full runs and a sub-command; `stun help` is `stun --help`; an
  // unknown name is refused as on the command line.
  void helpCommandEqualsTheHelpOption() {
    QVERIFY(run_stun({"--help"}).out.contains("help "));
    for (const QStringList& cmd : {QStringList{"eval"}, QStringList{"train-teacher"},
                                   QStringList{"experiment"}, QStringList{}}) {
      const Result by_command = run_stun(QStringList{"help"} + cmd);
      const Result by_option = run_stun(cmd + QStringList{"--help"});
      QCOMPARE(by_command.code, 0);
      QCOMPARE(by_command.out, by_option.out);
      QVERIFY(by_command.out.contains("usage: stun"));
    }
    const Result unknown = run_stun({"help", "frobnicate"});
    QCOMPARE(unknown.code, 1);
    QVERIFY2(unknown.err.contains("unknown command 'frobnicate'"), qPrintable(unknown.err));
  }

  // The man page comes from the option definitions: every command's section
  // and its options, escaped for troff.
  void manPageFromTheOptionDefinitions() {
    QProcess p;
    QProcessEnvironment env = QProcessEnvironment::systemEnvironment();
    env.insert("STUN_MAN_PAGE", "1");
    env.insert("STUN_MAN_DATE", "2026-01-02");
    p.setProcessEnvironment(env);
    p.start(qEnvironmentVariable("STUN_BINARY"), {});
    QVERIFY(p.waitForFinished(60000));
    QCOMPARE(p.exitCode(), 0);
    const QString page = QString::fromUtf8(p.readAllStandardOutput());
    QVERIFY2(page.startsWith(".\\\""), qPrintable(page.left(80)));
    QVERIFY(page.contains(".TH STUN 1 \"2026-01-02\""));
    for (const char* cmd : {"eval", "train-teacher", "gui", "demo", "help"})
      QVERIFY2(page.contains(QString(".SS \"%1\"").arg(QString(cmd).replace("-", "\\-"))), cmd);
    QVERIFY(page.contains("\\fB\\-\\-db\\-mu\\fR \\fIFILE\\fR"));  // eval's option, escaped
    QVERIFY(page.contains("\\fB\\-\\-preset\\fR"));                // stun-full's commands too
    for (const QString& line : page.split('\n'))
      QVERIFY2(
          !line.startsWith("'") && !(line.startsWith(".") && line.size() > 1 && line[1].isSpace()),
          qPrintable(line));
  }

  // `stun` links neither LibTorch, Qt nor OpenCV's codecs; the commands that need them run in
  // the stun-full beside it, with the same arguments; without stun-full those
  // commands say what is missing and where it was looked for, and the light
  // ones still run.
  void lightBinaryHandsHeavyCommandsToStunFull() {
    const QString stun = qEnvironmentVariable("STUN_BINARY");
    QProcess ldd;
    ldd.start("ldd", {stun});
    QVERIFY(ldd.waitForFinished(30000));
    const QString libs = QString::fromUtf8(ldd.readAllStandardOutput());
    QVERIFY2(libs.contains("libhdf5"), qPrintable(libs));  // ldd did list the libraries
    for (const char* heavy : {"libtorch", "libc10", "libQt6", "libopencv_imgcodecs", "libgdal"})
      QVERIFY2(!libs.contains(heavy), qPrintable(heavy + (": " + libs)));
    const QString full = QFileInfo(stun).dir().filePath("stun-full");
    QVERIFY2(QFileInfo(full).isExecutable(), qPrintable(full));

    // Options before the command reach stun-full unchanged.
    Result r = run_stun({"--threads", "1", "train-teacher", "--help"});
    QCOMPARE(r.code, 0);
    QVERIFY2(r.out.contains("stun train-teacher") && r.out.contains("--loss"), qPrintable(r.out));
    r = run_stun({"--threads", "0", "report", "x.h5"});  // stun's own check, before any hand-over
    QVERIFY(r.code != 0);
    QVERIFY2(r.err.contains("--threads"), qPrintable(r.err));
    r = run_stun({"report", path("no-such-run.h5"), "--out", path("no-report")});  // stun-full's
    QCOMPARE(r.code, 1);
    QVERIFY2(r.err.contains("no-such-run.h5"), qPrintable(r.err));

    QTemporaryDir alone;
    const QString copy = alone.filePath("stun");
    QVERIFY(QFile::copy(stun, copy));
    QProcess p;
    p.start(copy, {"train-teacher", "--help"});
    QVERIFY(p.waitForFinished(30000));
    QCOMPARE(p.exitCode(), 1);
    const QString err = QString::fromUtf8(p.readAllStandardError());
    QVERIFY2(err.contains("stun train-teacher runs in stun-full") &&
                 err.contains(alone.filePath("stun-full")) && err.contains("libexec/stun"),
             qPrintable(err));
    p.start(copy, {"info", path("q.npy")});
    QVERIFY(p.waitForFinished(30000));
    QCOMPARE(p.exitCode(), 0);
    QVERIFY(QString::fromUtf8(p.readAllStandardOutput()).contains("shape (300, 32)"));
  }

  // eval from .npy: the printed table, the JSON and the run file agree with
  // the engine called in-process on the same arrays.
  void evalFromNpyMatchesTheEngine() {
    Result r = run_stun({"eval",
                         "--db-mu",
                         path("db.npy"),
                         "--q-mu",
                         path("q.npy"),
                         "--q-sigma-sq",
                         path("q_var.npy"),
                         "--db-sigma-sq",
                         path("db_var.npy"),
                         "--db-utm",
                         path("db_utm.npy"),
                         "--q-utm",
                         path("q_utm.npy"),
                         "--name",
                         "mine",
                         "--json",
                         path("m.json"),
                         "--out",
                         path("run.h5"),
                         "--threads",
                         "1"});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    QVERIFY(r.out.contains("r@1/5/10"));
    QVERIFY(r.out.contains("mine"));
    const QJsonObject j = read_json(path("m.json"));
    const QJsonObject ds = j["dataset"].toObject();
    QCOMPARE(ds["radius_m"].toDouble(), 10.0);
    QCOMPARE(ds["num_queries"].toInt(), 300);
    QCOMPARE(ds["num_evaluated"].toInt() + ds["num_culled"].toInt(), 300);
    const QJsonObject m = j["methods"].toObject()["mine"].toObject();

    PlaceDataset d;
    d.utm_db = data_.utm_db;
    d.utm_q = data_.utm_q;
    d.db_images.assign(600, "");
    d.q_images.assign(300, "");
    std::vector<MethodDescriptors> md(1);
    md[0].name = "mine";
    md[0].db_mu = data_.db_mu;
    md[0].q_mu = data_.q_mu;
    md[0].q_sigma_sq = data_.q_sigma_sq;
    const EvaluatedRun e = evaluate_run(build_run(d, md, 10.0, 10));
    const MethodEvaluation& me = e.methods.front().second;
    QCOMPARE(m["recall"].toObject()["1"].toDouble(), me.recall.at(1));
    QCOMPARE(m["map"].toObject()["10"].toDouble(), me.map.at(10));
    QCOMPARE(m["ap"].toDouble(), me.pr.ap);
    QCOMPARE(m["ece"].toObject()["recall@1"].toDouble(),
             me.calibration.find({MetricSpec::Kind::Recall, 1})->ece);
    QCOMPARE(m["ece"].toObject().size(), 7);
    QCOMPARE(m["bins"].toObject()["counts"].toArray().size(), 10);
    QCOMPARE(m["cleaning"].toObject()["fractions"].toArray().size(), 10);
    QCOMPARE(m["recall"].toObject()["1"].toDouble(), m["map"].toObject()["1"].toDouble());

    // The run file evaluates to the same numbers.
    r = run_stun({"eval", path("run.h5"), "--json", path("m2.json")});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    const QJsonObject m2 = read_json(path("m2.json"))["methods"].toObject()["mine"].toObject();
    QCOMPARE(m2["recall"], m["recall"]);
    QCOMPARE(m2["ece"], m["ece"]);
    // A different radius recomputes the positives from the stored positions.
    r = run_stun({"eval", path("run.h5"), "--radius", "25", "--json", path("m25.json")});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    const QJsonObject j25 = read_json(path("m25.json"));
    QCOMPARE(j25["dataset"].toObject()["radius_m"].toDouble(), 25.0);
    QVERIFY(j25["methods"].toObject()["mine"].toObject()["recall"].toObject()["1"].toDouble() >=
            me.recall.at(1));
    // Ds = 0 has no calibration block.
    r = run_stun({"eval", "--db-mu", path("db.npy"), "--q-mu", path("q.npy"), "--db-utm",
                  path("db_utm.npy"), "--q-utm", path("q_utm.npy"), "--json", path("m0.json")});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    QVERIFY(
        !read_json(path("m0.json"))["methods"].toObject()["external"].toObject().contains("ece"));
  }

  // Issue 18's rough edges, as a user meets them on the command line.
  void roughEdgesFailEarlyAndSayWhy() {
    // Database variances without query variances give no uncertainty:
    // refused before any file is read (no run file, no evaluation).
    Result r = run_stun({"eval", "--db-mu", path("db.npy"), "--q-mu", path("q.npy"), "--db-utm",
                         path("db_utm.npy"), "--q-utm", path("q_utm.npy"), "--db-sigma-sq",
                         path("no_such_sigma.npy"), "--out", path("half.h5")});
    QCOMPARE(r.code, 1);
    QVERIFY2(r.err.contains("--q-sigma-sq") && !r.err.contains("no_such_sigma"), qPrintable(r.err));
    QVERIFY(!QFile::exists(path("half.h5")));

    // Query-only variances, what most evaluations have, go to a run file,
    // which evaluates to the same numbers, calibration included.
    r = run_stun({"eval", "--db-mu", path("db.npy"), "--q-mu", path("q.npy"), "--db-utm",
                  path("db_utm.npy"), "--q-utm", path("q_utm.npy"), "--q-sigma-sq",
                  path("q_var.npy"), "--out", path("qonly.h5"), "--json", path("qonly.json")});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    r = run_stun({"eval", path("qonly.h5"), "--json", path("qonly2.json")});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    const QJsonObject direct =
        read_json(path("qonly.json"))["methods"].toObject()["external"].toObject();
    const QJsonObject stored =
        read_json(path("qonly2.json"))["methods"].toObject()["external"].toObject();
    QVERIFY(direct.contains("ece"));
    QCOMPARE(stored["ece"], direct["ece"]);
    QCOMPARE(stored["recall"], direct["recall"]);
    r = run_stun({"info", path("qonly.h5")});
    QVERIFY2(r.code == 0 && r.out.contains("Ds = 32"), qPrintable(r.out + r.err));

    // A headless screenshot writes no settings (recent files) into the user's
    // configuration; a run it cannot open is refused with the reason.
    r = run_stun({"eval", "--db-mu", path("db.npy"), "--q-mu", path("q.npy"), "--db-utm",
                  path("db_utm.npy"), "--q-utm", path("q_utm.npy"), "--out", path("shot.h5")});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    const QString config = path("config");
    QVERIFY(QDir().mkpath(config));
    QProcess p;
    QProcessEnvironment env = QProcessEnvironment::systemEnvironment();
    env.insert("XDG_CONFIG_HOME", config);
    env.insert("HOME", config);
    p.setProcessEnvironment(env);
    p.start(qEnvironmentVariable("STUN_BINARY"),
            {"gui", path("shot.h5"), "--screenshot", path("shots_settings"), "--platform",
             "offscreen"});
    QVERIFY(p.waitForFinished(120000));
    QVERIFY2(p.exitCode() == 0, p.readAllStandardError().constData());
    QVERIFY(QFile::exists(path("shots_settings")));
    QVERIFY2(
        QDir(config).entryList(QDir::AllEntries | QDir::NoDotAndDotDot | QDir::Hidden).isEmpty(),
        qPrintable(QDir(config).entryList(QDir::AllEntries | QDir::NoDotAndDotDot).join(", ")));

    QFile junk(path("junk.h5"));
    QVERIFY(junk.open(QIODevice::WriteOnly));
    junk.write("\x89HDF\r\n\x1a\nnot really an HDF5 file, only its signature");
    junk.close();
    r = run_stun(
        {"gui", path("junk.h5"), "--screenshot", path("shots_junk"), "--platform", "offscreen"});
    QCOMPARE(r.code, 1);
    QVERIFY2(r.err.contains("cannot open " + path("junk.h5") + ": "), qPrintable(r.err));
    QVERIFY2(!r.err.contains("HDF5-DIAG"), qPrintable(r.err));
  }

  // Derived methods: by default of every method without a variance, named
  // with --derived-from, none with --derived none; never written by --out;
  // an unknown base or kind is an error naming it.
  void evalDerivedMethods() {
    // Ds = 0: "external" gets external:l2, external:pa, external:sue.
    Result r = run_stun({"eval", "--db-mu", path("db.npy"), "--q-mu", path("q.npy"), "--db-utm",
                         path("db_utm.npy"), "--q-utm", path("q_utm.npy"), "--json", path("d.json"),
                         "--out", path("plain.h5")});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    QVERIFY(r.out.contains("external:sue") && r.out.contains("AUC-PR / AUROC / R@100%P / EP"));
    QVERIFY(r.out.contains("top-1 distance"));  // external's own decision metrics, marked
    const QJsonObject ms = read_json(path("d.json"))["methods"].toObject();
    QCOMPARE(ms.keys(), (QStringList{"external", "external:l2", "external:pa", "external:sue"}));
    const QJsonObject sue = ms["external:sue"].toObject();
    QCOMPARE(sue["derived_from"].toString(), QString("external"));
    QVERIFY(sue.contains("ece") && sue.contains("cleaning"));
    QCOMPARE(sue["decision"].toObject()["ranked_by"].toString(), QString("uncertainty"));
    // The L2 score ranks exactly as the method's own by-distance decision.
    QCOMPARE(ms["external:l2"].toObject()["decision"].toObject()["auc_pr"].toDouble(),
             ms["external"].toObject()["decision"].toObject()["auc_pr"].toDouble());
    r = run_stun({"info", path("plain.h5")});
    QVERIFY2(r.code == 0 && !r.out.contains("external:l2"), qPrintable(r.out));
    // From the run file: the same; none; one kind; a named base with a variance.
    r = run_stun({"eval", path("plain.h5"), "--derived", "none", "--json", path("d0.json")});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    QCOMPARE(read_json(path("d0.json"))["methods"].toObject().keys(), QStringList{"external"});
    r = run_stun({"eval", path("run.h5"), "--derived", "sue", "--derived-from", "mine", "--sue-k",
                  "5", "--json", path("d1.json")});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    QCOMPARE(read_json(path("d1.json"))["methods"].toObject().keys(),
             (QStringList{"mine", "mine:sue"}));
    r = run_stun({"eval", path("run.h5"), "--derived-from", "nobody"});
    QCOMPARE(r.code, 1);
    QVERIFY2(r.err.contains("'nobody'") && r.err.contains("mine"), qPrintable(r.err));
    r = run_stun({"eval", path("run.h5"), "--derived", "l2,lowe"});
    QCOMPARE(r.code, 1);
    QVERIFY2(r.err.contains("'lowe'"), qPrintable(r.err));
    r = run_stun({"eval", path("run.h5"), "--sue-k", "0"});
    QCOMPARE(r.code, 1);
    QVERIFY2(r.err.contains("--sue-k"), qPrintable(r.err));
  }

  // --data replaces the UTM arrays; the radius is sqrt(nonTrivPosDistSqThr).
  // The released STUN evaluation's result pickle, written by the peer's
  // code path (tests/python/stun_pickle_writer.py) against a structure file:
  // import, eval directly, and a wrong .mat refused with no output file.
  void importStunPickle() {
    PlaceDataset d = city_dataset();
    write_structure_file(spath("pk_test.mat"), d);
    d.utm_q.rows = 299;  // another split: one query fewer
    d.utm_q.data.resize(299 * 2);
    d.q_images.pop_back();
    write_structure_file(spath("pk_other.mat"), d);
    QProcess py;
    py.start("/usr/bin/python3",
             {qEnvironmentVariable("STUN_TEST_SOURCE_DIR") + "/python/stun_pickle_writer.py",
              path("pk_test.mat"), path("db.npy"), path("q.npy"), path("db_var.npy"),
              path("q_var.npy"), path("results.pickle")});
    QVERIFY(py.waitForFinished(120000));
    QVERIFY2(py.exitCode() == 0, py.readAllStandardError().constData());

    Result r = run_stun({"info", path("results.pickle")});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    QVERIFY2(r.out.contains("9 objects") && r.out.contains("whole_var: array <f4 (900, 32)") &&
                 r.out.contains("gt: array |O8") && r.out.contains("of arrays (first: <i8"),
             qPrintable(r.out));
    r = run_stun({"import", "stun-pickle", path("results.pickle"), "--data", path("pk_test.mat"),
                  "--out", path("pk.h5"), "--name", "released"});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    QVERIFY2(r.out.contains("method released, D = 32, Ds = 32, K = 10"), qPrintable(r.out));
    r = run_stun({"eval", path("pk.h5"), "--json", path("pk1.json"), "--derived", "none"});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    r = run_stun({"eval", path("results.pickle"), "--data", path("pk_test.mat"), "--name",
                  "released", "--json", path("pk2.json"), "--derived", "none"});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    const QJsonObject a = read_json(path("pk1.json"))["methods"].toObject()["released"].toObject();
    const QJsonObject b = read_json(path("pk2.json"))["methods"].toObject()["released"].toObject();
    QCOMPARE(a["recall"], b["recall"]);
    QCOMPARE(a["ece"], b["ece"]);
    // The same descriptors from .npy: the same numbers (the pickle's faiss
    // ranking is the exact kNN here).
    r = run_stun({"eval", "--db-mu", path("db.npy"), "--q-mu", path("q.npy"), "--q-sigma-sq",
                  path("q_var.npy"), "--db-sigma-sq", path("db_var.npy"), "--data",
                  path("pk_test.mat"), "--name", "released", "--json", path("pk3.json"),
                  "--derived", "none"});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    const QJsonObject c = read_json(path("pk3.json"))["methods"].toObject()["released"].toObject();
    QCOMPARE(a["recall"], c["recall"]);
    QCOMPARE(a["ece"], c["ece"]);

    r = run_stun({"import", "stun-pickle", path("results.pickle"), "--data", path("pk_other.mat"),
                  "--out", path("bad.h5")});
    QCOMPARE(r.code, 1);
    QVERIFY2(r.err.contains("pk_other.mat") && r.err.contains("results.pickle"), qPrintable(r.err));
    QVERIFY(!QFile::exists(path("bad.h5")));
    // A scripted GUI cannot answer the structure-file dialog: --data.
    r = run_stun(
        {"gui", path("results.pickle"), "--screenshot", path("shots"), "--platform", "offscreen"});
    QCOMPARE(r.code, 1);
    QVERIFY2(r.err.contains("--data"), qPrintable(r.err));
    r = run_stun({"eval", path("results.pickle")});
    QCOMPARE(r.code, 1);
    QVERIFY2(r.err.contains("--data"), qPrintable(r.err));
    r = run_stun({"import", "stun-pickle", path("db.npy"), "--data", path("pk_test.mat"), "--out",
                  path("bad.h5")});
    QCOMPARE(r.code, 1);
    QVERIFY2(r.err.contains("db.npy") && r.err.contains("PROTO"), qPrintable(r.err));
    QVERIFY(!QFile::exists(path("bad.h5")));
    r = run_stun({"import", "msls", path("db.npy")});
    QCOMPARE(r.code, 1);
    QVERIFY2(r.err.contains("stun-pickle"), qPrintable(r.err));
  }

  // stun export: descriptors as VPR-methods-evaluation names them (read
  // back with numpy), predictions as csv, txt and MSLS submission lines.
  // Runs after importStunPickle, whose run file has image names.
  void exportDescriptorsAndPredictions() {
    QVERIFY(QFile::exists(path("pk.h5")));
    Result r = run_stun(
        {"export", "descriptors", path("pk.h5"), "--method", "released", "--out", path("exp")});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    QCOMPARE(read_npy_f32(spath("exp/database_descriptors.npy")).data, data_.db_mu.data);
    QCOMPARE(read_npy_f32(spath("exp/queries_variances.npy")).data, data_.q_sigma_sq.data);
    QCOMPARE(read_npy_f64(spath("exp/queries_utm.npy")).data, data_.utm_q.data);
    QProcess py;
    py.start("/usr/bin/python3", {"-c",
                                  "import numpy as np, sys; d = sys.argv[1]; "
                                  "a = np.load(d + '/database_descriptors.npy'); "
                                  "b = np.load(d + '/queries_descriptors.npy'); "
                                  "print(a.shape, b.shape, a.dtype)",
                                  path("exp")});
    QVERIFY(py.waitForFinished(60000));
    QCOMPARE(QString::fromUtf8(py.readAllStandardOutput()).trimmed(),
             QString("(600, 32) (300, 32) float32"));

    r = run_stun({"export", "predictions", path("pk.h5"), "--method", "released", "--format", "csv",
                  "--k", "3", "--out", path("p.csv")});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    QFile csv(path("p.csv"));
    QVERIFY(csv.open(QIODevice::ReadOnly));
    const QStringList lines = QString::fromUtf8(csv.readAll()).split('\n', Qt::SkipEmptyParts);
    QCOMPARE(lines.size(), 301);
    QCOMPARE(lines[0], QString("query,uncertainty,db_1,distance_1,metres_1,correct_1,db_2,"
                               "distance_2,metres_2,correct_2,db_3,distance_3,metres_3,correct_3"));
    const QStringList row = lines[1].split(',');
    QCOMPARE(row.size(), 14);
    QCOMPARE(row[0], QString("q/0.jpg"));
    QVERIFY(row[1].toDouble() > 0);
    QVERIFY(row[2].startsWith("db/"));
    QVERIFY(row[5] == "0" || row[5] == "1");
    r = run_stun(
        {"export", "predictions", path("pk.h5"), "--format", "txt", "--out", path("p.txt")});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    QFile txt(path("p.txt"));
    QVERIFY(txt.open(QIODevice::ReadOnly));
    const QStringList tl = QString::fromUtf8(txt.readAll()).split('\n', Qt::SkipEmptyParts);
    QCOMPARE(tl.size(), 300);
    QCOMPARE(tl[0].split(' ').size(), 11);
    QVERIFY(tl[0].split(' ').front().endsWith("q/0.jpg"));
    r = run_stun({"export", "predictions", path("pk.h5"), "--format", "msls", "--k", "5", "--out",
                  path("p.msls")});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    QFile msls(path("p.msls"));
    QVERIFY(msls.open(QIODevice::ReadOnly));
    const QString first = QString::fromUtf8(msls.readLine()).trimmed();
    QCOMPARE(first.split(' ').size(), 6);
    QCOMPARE(first.split(' ').front(), QString("0"));
    // A derived method: its base's ranking with its own uncertainty.
    r = run_stun({"export", "predictions", path("pk.h5"), "--derived-from", "released", "--method",
                  "released:sue", "--out", path("sue.csv")});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    // Pairs: one PNG per query (placeholders here: the run's images do not exist).
    r = run_stun({"export", "pairs", path("pk.h5"), "--method", "released", "--most-uncertain", "3",
                  "--k", "4", "--out", path("pairs"), "--platform", "offscreen"});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    QCOMPARE(QDir(path("pairs")).entryList({"q*.png"}).size(), 3);
    QVERIFY(r.out.contains("missing images"));
    const QJsonObject m1 = read_json(path("pk1.json"))["methods"].toObject()["released"].toObject();
    const int evaluated =
        read_json(path("pk1.json"))["dataset"].toObject()["num_evaluated"].toInt();
    const int wrong =
        evaluated - int(std::lround(m1["recall"].toObject()["1"].toDouble() * evaluated));
    r = run_stun({"export", "pairs", path("pk.h5"), "--only-wrong", "--k", "2", "--out",
                  path("wrong"), "--platform", "offscreen"});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    QCOMPARE(QDir(path("wrong")).entryList({"q*.png"}).size(), wrong);
    // Named queries; their local-feature matches (the images are missing
    // here, so the figure says so); a query index outside the run refused.
    r = run_stun({"export", "pairs", path("pk.h5"), "--queries", "0,2", "--local-features", "--out",
                  path("named"), "--platform", "offscreen"});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    QCOMPARE(QDir(path("named")).entryList({"q*.png"}),
             QStringList({"q000000.png", "q000002.png"}));
    QVERIFY2(r.out.contains("local-feature matches") && r.out.contains("missing images"),
             qPrintable(r.out));
    r = run_stun({"export", "pairs", path("pk.h5"), "--queries", "0,999999", "--out",
                  path("named2"), "--platform", "offscreen"});
    QCOMPARE(r.code, 1);
    QVERIFY2(r.err.contains("'999999' is not a query index"), qPrintable(r.err));
    QVERIFY(!QDir(path("named2")).exists());
    // Bad input: named, exit 1, no file.
    r = run_stun(
        {"export", "predictions", path("pk.h5"), "--method", "nobody", "--out", path("none.csv")});
    QCOMPARE(r.code, 1);
    QVERIFY2(r.err.contains("'nobody'"), qPrintable(r.err));
    QVERIFY(!QFile::exists(path("none.csv")));
    r = run_stun(
        {"export", "predictions", path("pk.h5"), "--format", "xml", "--out", path("none.csv")});
    QCOMPARE(r.code, 1);
    QVERIFY(!QFile::exists(path("none.csv")));
    r = run_stun({"export", "predictions", path("pk.h5"), "--k", "11", "--out", path("none.csv")});
    QCOMPARE(r.code, 1);
    QVERIFY2(r.err.contains("top 10"), qPrintable(r.err));
    r = run_stun({"export", "predictions", path("run.h5"), "--out", path("none.csv")});
    QCOMPARE(r.code, 1);  // made from positions alone: no image names
    QVERIFY2(r.err.contains("no image names"), qPrintable(r.err));
    QVERIFY(!QFile::exists(path("none.csv")));
    // A k below 1 is refused, and so is an option the mode does not use.
    for (const char* k : {"0", "-3"}) {
      r = run_stun({"export", "predictions", path("pk.h5"), "--k", k, "--out", path("none.csv")});
      QCOMPARE(r.code, 1);
      QVERIFY2(r.err.contains("--k"), qPrintable(r.err));
    }
    r = run_stun({"export", "descriptors", path("pk.h5"), "--method", "released", "--k", "3",
                  "--out", path("none")});
    QCOMPARE(r.code, 1);
    QVERIFY2(r.err.contains("--k does not apply"), qPrintable(r.err));
    QVERIFY(!QFile::exists(path("none.csv")) && !QFile::exists(path("none")));
  }

  // Every numeric option takes a plain decimal number, finite and in its
  // range, naming the option otherwise: no NaN, no hex, no trailing junk.
  void numericOptionsAreStrict() {
    const QString run = path("run.h5");
    for (const char* radius : {"nan", "inf", "0x10", "10m", "-1", ""}) {
      Result r = run_stun({"eval", run, "--radius", radius, "--json", path("strict.json")});
      QCOMPARE(r.code, 1);
      QVERIFY2(r.err.contains("--radius"), qPrintable(radius + (": " + r.err)));
      QVERIFY(!QFile::exists(path("strict.json")));
    }
    for (const char* bins : {"0x10", "1e1", "3.5", "0", "12abc"}) {
      Result r = run_stun({"eval", run, "--bins", bins});
      QCOMPARE(r.code, 1);
      QVERIFY2(r.err.contains("--bins"), qPrintable(bins + (": " + r.err)));
    }
    Result r = run_stun({"eval", run, "--k", "5"});  // --k builds a run from descriptors only
    QCOMPARE(r.code, 1);
    QVERIFY2(r.err.contains("--k"), qPrintable(r.err));
    r = run_stun({"eval", run, "--radius", "25.5e0", "--bins", "+7"});
    QVERIFY2(r.code == 0, qPrintable(r.err));
  }

  // Under an address-space limit (ulimit -v, as shared clusters set) the
  // program starts or says what it needs within seconds; OpenBLAS's
  // load-time constructor used to retry a failed mmap forever.
  void addressSpaceLimit() {
    auto limited = [&](int kib, const QStringList& args) {
      QProcess p;
      QStringList quoted;
      for (const QString& a : args) quoted << "'" + a + "'";
      p.start("/bin/sh", {"-c", QString("ulimit -v %1 && exec '%2' %3")
                                    .arg(kib)
                                    .arg(qEnvironmentVariable("STUN_BINARY"), quoted.join(' '))});
      if (!p.waitForFinished(30000)) {
        p.kill();
        p.waitForFinished();
        return Result{-2, {}, "hung under ulimit -v " + QString::number(kib)};
      }
      return Result{p.exitStatus() == QProcess::NormalExit ? p.exitCode() : -1,
                    QString::fromUtf8(p.readAllStandardOutput()),
                    QString::fromUtf8(p.readAllStandardError())};
    };
    Result r = limited(100000, {"--help"});  // no BLAS needed: it starts
    QVERIFY2(r.code == 0, qPrintable(r.err));
    r = limited(150000, {"eval", path("run.h5")});
    QCOMPARE(r.code, 1);
    QVERIFY2(r.err.contains("address-space limit") && r.err.contains("ulimit -v"),
             qPrintable(r.err));
    r = limited(300000, {"eval", path("run.h5")});  // one BLAS thread fits
    QVERIFY2(r.code == 0, qPrintable(r.err));
    r = limited(300000, {"train-teacher", "--data", path("nowhere"), "--out", path("nowhere")});
    QCOMPARE(r.code, 1);  // stun-full (LibTorch) needs more: said before it starts
    QVERIFY2(r.err.contains("address-space limit") && r.err.contains("LibTorch"),
             qPrintable(r.err));
  }

  // A --screenshot that cannot be written says why, naming it.
  void guiScreenshotFolderRefused() {
    QFile file(path("a-file"));
    QVERIFY(file.open(QIODevice::WriteOnly));
    file.close();
    Result r = run_stun(
        {"gui", path("run.h5"), "--screenshot", path("a-file"), "--platform", "offscreen"});
    QCOMPARE(r.code, 1);
    QVERIFY2(r.err.contains("a-file") && r.err.contains("not a folder"), qPrintable(r.err));
  }

  void evalWithStructureFile() {
    PlaceDataset d = city_dataset();
    d.non_triv_pos_dist_sq_thr = 144.0;  // 12 m
    write_structure_file(spath("city_test.mat"), d);
    Result r =
        run_stun({"eval", "--db-mu", path("db.npy"), "--q-mu", path("q.npy"), "--data",
                  path("city_test.mat"), "--json", path("ms.json"), "--out", path("runs.h5")});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    const QJsonObject ds = read_json(path("ms.json"))["dataset"].toObject();
    QCOMPARE(ds["radius_m"].toDouble(), 12.0);
    QCOMPARE(ds["name"].toString(), QString("city"));
    QCOMPARE(ds["split"].toString(), QString("test"));
    r = run_stun({"info", path("runs.h5")});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    QVERIFY(r.out.contains("STUN run file"));
    QVERIFY(r.out.contains("db/0.jpg"));
    r = run_stun({"info", path("city_test.mat")});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    QVERIFY(r.out.contains("database images: 600"));
    QVERIFY(r.out.contains("STUN evaluation radius 12 m"));
    r = run_stun({"info", path("q.npy")});
    QCOMPARE(r.code, 0);
    QVERIFY(r.out.contains("shape (300, 32)"));
  }

  void badInput_data() {
    QTest::addColumn<QString>("setup");
    QTest::addColumn<QString>("file");
    QTest::addColumn<QString>("problem");
    QTest::newRow("wrong dtype") << "int"
                                 << "ints.npy"
                                 << "dtype";
    QTest::newRow("utm not Nx2") << "utm3"
                                 << "utm3.npy"
                                 << "expected N x 2";
    QTest::newRow("mismatched D") << "dim"
                                  << "q16.npy"
                                  << "D = ";
    QTest::newRow("mismatched N") << "rows"
                                  << "q_short.npy"
                                  << "rows";
    QTest::newRow("NaN") << "nan"
                         << "q_nan.npy"
                         << "NaN";
    QTest::newRow("truncated npy") << "trunc"
                                   << "q_trunc.npy"
                                   << "truncated";
    QTest::newRow("not a mat file") << "mat"
                                    << "bogus.mat"
                                    << "bogus.mat";
    QTest::newRow("missing file") << "missing"
                                  << "absent.npy"
                                  << "absent.npy";
    QTest::newRow("truncated run file") << "runtrunc"
                                        << "half.h5"
                                        << "half.h5";
  }
  void badInput() {
    QFETCH(QString, setup);
    QFETCH(QString, file);
    QFETCH(QString, problem);
    QStringList args{"eval",           "--db-mu",  path("db.npy"),     "--q-mu",
                     path("q.npy"),    "--db-utm", path("db_utm.npy"), "--q-utm",
                     path("q_utm.npy")};
    auto replace = [&](const QString& opt, const QString& value) {
      args[args.indexOf(opt) + 1] = value;
    };
    if (setup == "int") {
      MatrixI64 m(300, 32, 1);
      write_npy(spath(file), m);
      replace("--q-mu", path(file));
    } else if (setup == "utm3") {
      write_npy(spath(file), MatrixD(300, 3, 0.0));
      replace("--q-utm", path(file));
    } else if (setup == "dim") {
      write_npy(spath(file), MatrixF(300, 16, 0.5f));
      replace("--q-mu", path(file));
    } else if (setup == "rows") {
      write_npy(spath(file), MatrixF(299, 32, 0.5f));
      replace("--q-mu", path(file));
    } else if (setup == "nan") {
      MatrixF m = data_.q_mu;
      m(7, 3) = NAN;
      write_npy(spath(file), m);
      replace("--q-mu", path(file));
    } else if (setup == "trunc") {
      std::filesystem::copy_file(spath("q.npy"), spath(file));
      std::filesystem::resize_file(spath(file), std::filesystem::file_size(spath(file)) / 2);
      replace("--q-mu", path(file));
    } else if (setup == "mat") {
      std::ofstream(spath(file)) << "MATLAB 5.0 MAT-file, but nothing else follows";
      args = QStringList{"eval",        "--db-mu", path("db.npy"), "--q-mu",
                         path("q.npy"), "--data",  path(file)};
    } else if (setup == "missing") {
      replace("--q-mu", path(file));
    } else if (setup == "runtrunc") {
      QVERIFY(QFile::exists(path("run.h5")));
      std::filesystem::copy_file(spath("run.h5"), spath(file),
                                 std::filesystem::copy_options::overwrite_existing);
      std::filesystem::resize_file(spath(file), std::filesystem::file_size(spath(file)) / 2);
      args = QStringList{"eval", path(file)};
    }
    const QString out = path("out_" + setup + ".h5");
    args << "--out" << out << "--json" << path("out_" + setup + ".json");
    const Result r = run_stun(args);
    QVERIFY2(r.code != 0, qPrintable(r.out));
    QVERIFY(r.code != -1);  // an exit, not a crash
    QVERIFY2(r.err.contains(file), qPrintable(r.err));
    QVERIFY2(r.err.contains(problem), qPrintable(r.err));
    QVERIFY(!QFile::exists(out));
    QVERIFY(!QFile::exists(path("out_" + setup + ".json")));
    // No temporary files are left in the folder either.
    for (const auto& e : std::filesystem::directory_iterator(dir_.path().toStdString())) {
      QVERIFY2(e.path().filename().string().find(".tmp-") == std::string::npos, e.path().c_str());
    }
  }

  void threadsOption() {
    Result r = run_stun({"--threads", "0", "info", path("q.npy")});
    QVERIFY(r.code != 0);
    QVERIFY(r.err.contains("--threads"));
  }

  // The whole demo pipeline on the tiny city with the tiny preset and a few
  // tuples per epoch: city -> teacher -> student -> run.h5 (teacher, stun)
  // -> metrics -> report; a second run reuses every stage.
  void demoRunsAndReuses() {
    const QString out = path("demo");
    const QStringList args{"demo",  "--out",           out,    "--no-gui", "--city-preset",
                           "tiny",  "--preset",        "tiny", "--set",    "tuples_per_epoch=16",
                           "--set", "student_epochs=1"};
    Result r = run_stun(args);
    QVERIFY2(r.code == 0, qPrintable(r.err));
    for (const char* f :
         {"/run.h5", "/val_run.h5", "/synthcity.features.h5", "/report/decisions.json",
          "/metrics.json", "/teacher/best.pt", "/teacher/done.json", "/student/best.pt",
          "/student/done.json", "/report/index.html", "/city/manifest.json"}) {
      QVERIFY2(QFile::exists(out + f), f);
    }
    const QJsonObject m = read_json(out + "/metrics.json")["methods"].toObject();
    QVERIFY(m.contains("teacher"));
    QVERIFY(m.contains("stun"));
    // The teacher verified: its inlier-count and re-ranked methods.
    QVERIFY(m.contains("teacher:inliers"));
    QVERIFY(m.contains("teacher:rerank"));
    QVERIFY2(r.out.contains("re-ranked by inliers: recall@1"), qPrintable(r.out));
    QVERIFY(r.out.contains("STUN ECE_r@1"));
    {
      // The report says when its run was made, as the run file does.
      QFile index(out + "/report/index.html");
      QVERIFY(index.open(QIODevice::ReadOnly));
      const QString html = QString::fromUtf8(index.readAll());
      QVERIFY2(html.contains("run created</dt><dd>20"), "the report's run has no creation time");
    }
    QVERIFY(r.out.contains("total"));
    // The default student: from the teacher's initial weights.
    QVERIFY2(r.out.contains("started from the teacher's random initialisation (seed 1)"),
             qPrintable(r.out));
    r = run_stun(args, 540000);
    QVERIFY2(r.code == 0, qPrintable(r.err));
    // city, teacher, student, both run files and both runs' verification
    QCOMPARE(r.out.count("reusing"), 7);

    // Other settings are never a silent reuse: another --set changes the
    // teacher's preset, another --seed the city; each is an error naming
    // the folder, and nothing is retrained over it.
    QStringList other = args;
    other[other.indexOf("tuples_per_epoch=16")] = "tuples_per_epoch=24";
    r = run_stun(other);
    QVERIFY(r.code != 0);
    QVERIFY2(r.err.contains("other settings") && r.err.contains("teacher"), qPrintable(r.err));
    r = run_stun(QStringList(args) << "--seed"
                                   << "2");
    QVERIFY(r.code != 0);
    QVERIFY2(r.err.contains("seed 1") && r.err.contains("city"), qPrintable(r.err));
  }
};

QTEST_GUILESS_MAIN(CliTest)
#include "cli_test.moc"
