// `stun experiment table1` as a user runs it, on the tiny synthetic city
// with the tiny preset and two steps per epoch: every method trained, one
// run file with all ten (the paper's eight rows and the contrastive and
// quadruplet teachers), Table I in CSV / Markdown / LaTeX, the nuisance
// table, the report; a second run reuses every stage.

#include <QFile>
#include <QFileInfo>
#include <QJsonDocument>
#include <QJsonObject>
#include <QProcess>
#include <QTemporaryDir>
#include <QtTest>

#include <filesystem>

#include "core/io/run_file.h"

using namespace stun;
namespace fs = std::filesystem;

namespace {

struct Result {
  int code = -1;
  QString out, err;
};

Result run_stun(const QStringList& args) {
  QProcess p;
  p.start(qEnvironmentVariable("STUN_BINARY"), args);
  if (!p.waitForFinished(900000)) return {};
  return {p.exitStatus() == QProcess::NormalExit ? p.exitCode() : -1,
          QString::fromUtf8(p.readAllStandardOutput()),
          QString::fromUtf8(p.readAllStandardError())};
}

QString slurp(const QString& path) {
  QFile f(path);
  return f.open(QIODevice::ReadOnly) ? QString::fromUtf8(f.readAll()) : QString();
}

}  // namespace

class ExperimentCliTest : public QObject {
  Q_OBJECT
  QTemporaryDir dir_;
  QString path(const QString& name) const { return dir_.path() + "/" + name; }

 private Q_SLOTS:
  void initTestCase() {
    QVERIFY(dir_.isValid());
    QVERIFY2(!qEnvironmentVariable("STUN_BINARY").isEmpty(), "STUN_BINARY not set");
    const Result r = run_stun(
        {"synth", "--out", path("city"), "--preset", "tiny", "--db", "120", "--queries", "40"});
    QVERIFY2(r.code == 0, qPrintable(r.err));
  }

  void table1WritesEveryFile() {
    const QStringList args{
        "experiment",  "table1", "--data",      path("city"), "--out",      path("exp"),
        "--preset",    "tiny",   "--set",       "epochs=1",   "--set",      "student_epochs=1",
        "--max-steps", "2",      "--mc-passes", "3",          "--platform", "offscreen"};
    Result r = run_stun(args);
    QVERIFY2(r.code == 0, qPrintable(r.out + r.err));
    for (const char* f : {"table1.csv", "table1.md", "table1.tex", "nuisance.csv", "nuisance.md",
                          "seed1/run.h5", "seed1/table1.md", "report/index.html"}) {
      QVERIFY2(QFile::exists(path("exp/") + f), f);
    }
    const QString md = slurp(path("exp/table1.md"));
    for (const char* label :
         {"Standard triplet", "MC Dropout", "PFE w/o MLS", "PFE w/ MLS", "BTL",
          "STUN (contrastive)", "STUN (quadruplet)", "Contrastive teacher", "Quadruplet teacher"}) {
      QVERIFY2(md.contains(label), label);
    }
    QVERIFY(slurp(path("exp/table1.tex")).contains("\\toprule"));
    const QString csv = slurp(path("exp/table1.csv"));
    // header + 8 rows of the paper + 2 teachers + the triplet teacher's
    // derived L2, PA and SUE
    QCOMPARE(int(csv.count('\n')), 14);
    for (const char* label :
         {"Standard triplet (L2)", "Standard triplet (PA)", "Standard triplet (SUE)", "AUC-PR"})
      QVERIFY2(md.contains(label), label);
    QVERIFY(csv.contains("triplet:sue,Standard triplet (SUE),1,"));
    QVERIFY(csv.contains(",AUC-PR,AUC-PR_sd,AUROC,AUROC_sd,R@100P,R@100P_sd,EP,EP_sd,"));
    // Nuisance table: the seven methods with a variance and the three
    // derived ones, five columns each.
    const QString ncsv = slurp(path("exp/nuisance.csv"));
    QVERIFY(ncsv.startsWith("method,spearman_occluded_fraction,spearman_view_openness"));
    QCOMPARE(int(ncsv.count('\n')), 11);
    QVERIFY(r.out.contains("Spearman"));
    const RunFile run = read_run_file(path("exp/seed1/run.h5").toStdString());
    QCOMPARE(run.methods.size(), size_t(10));
    const std::vector<std::string> kinds{"teacher", "mc_dropout", "pfe",  "pfe_mls", "btl",
                                         "stun",    "stun",       "stun", "teacher", "teacher"};
    for (size_t i = 0; i < kinds.size(); ++i) QCOMPARE(run.methods[i].kind, kinds[i]);
    QCOMPARE(run.find_method("btl")->sigma_dim, int64_t(1));

    // Again: every stage reused, nothing trained.
    r = run_stun(QStringList(args) << "--no-report");
    QVERIFY2(r.code == 0, qPrintable(r.out + r.err));
    QVERIFY(!r.out.contains("trained in"));
    QVERIFY(r.out.contains("run file reused"));

    // A finished stage trained with other settings is never reused silently.
    r = run_stun(QStringList(args) << "--no-report"
                                   << "--dropout"
                                   << "0.3");
    QVERIFY(r.code != 0);
    QVERIFY2(r.err.contains("mc_dropout") && r.err.contains("other settings"), qPrintable(r.err));
  }

  // The student ablation in the same folder: Table I's teacher and student
  // are reused, the two other students trained, seven methods embedded (each
  // student at its kept and its last epoch), the ablation's columns written.
  void ablationReusesTable1sStages() {
    const QStringList args{
        "experiment",  "ablation", "--data",     path("city"), "--out",      path("exp"),
        "--preset",    "tiny",     "--set",      "epochs=1",   "--set",      "student_epochs=2",
        "--max-steps", "2",        "--platform", "offscreen",  "--no-report"};
    // student_epochs differs from Table I's run: its student is not reused.
    Result r = run_stun(args);
    QVERIFY(r.code != 0);
    QVERIFY2(r.err.contains("other settings"), qPrintable(r.err));
    QStringList same = args;
    same[same.indexOf("student_epochs=2")] = "student_epochs=1";
    r = run_stun(same);
    QVERIFY2(r.code == 0, qPrintable(r.out + r.err));
    QVERIFY(r.out.contains("seed 1: teacher: reused"));
    QVERIFY(r.out.contains("seed 1: student: reused"));
    QVERIFY(r.out.contains("student_trained_init trained in"));
    QVERIFY(r.out.contains("student_nll trained in"));
    const RunFile run = read_run_file(path("exp/seed1/ablation.h5").toStdString());
    const std::vector<std::string> names{
        "triplet",  "stun",         "stun_last", "stun_trained_init", "stun_trained_init_last",
        "stun_nll", "stun_nll_last"};
    QCOMPARE(run.methods.size(), names.size());
    for (size_t i = 0; i < names.size(); ++i) QCOMPARE(run.methods[i].name, names[i]);
    QVERIFY(run.find_method("stun_last")->checkpoint.find("student/last.pt") != std::string::npos);
    QVERIFY(run.find_method("stun_nll")->checkpoint.find("student_nll/best.pt") !=
            std::string::npos);
    const QString csv = slurp(path("exp/ablation.csv"));
    QVERIFY2(csv.startsWith("method,label,seeds,r@1,r@1_sd,ECE_r@1,ECE_r@1_sd,ECE_r@1_equal_mass,"),
             qPrintable(csv));
    QVERIFY(csv.contains(",u_spread,") && csv.contains(",u_min,") && csv.contains(",u_max,"));
    QCOMPARE(int(csv.count('\n')), 8);  // header + 7 rows
    const QString md = slurp(path("exp/ablation.md"));
    QVERIFY(md.contains("STUN from the trained teacher, last epoch"));
    QVERIFY(r.out.contains("The student ablation"));
    // Table I's files are untouched by the ablation.
    QCOMPARE(int(slurp(path("exp/table1.csv")).count('\n')), 14);
  }

  // A baseline started from a trained teacher, as `stun experiment` does.
  // The paper's pretrained start, emulated: a pretraining stage on a
  // disjoint corpus (another city), once for the experiment; the seed's
  // teacher is fine-tuned from it and its student starts from it; a rerun
  // reuses it, and another pretraining seed is refused naming the folder.
  void pretrainStageStartsTeacherAndStudent() {
    Result r = run_stun({"synth", "--out", path("corpus"), "--preset", "tiny", "--seed", "5",
                         "--db", "120", "--queries", "40"});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    const QStringList args{
        "experiment",  "table1", "--data",    path("city"),   "--out",       path("pre"),
        "--preset",    "tiny",   "--set",     "epochs=1",     "--set",       "student_epochs=1",
        "--max-steps", "2",      "--methods", "triplet,stun", "--no-report", "--pretrain-data",
        path("corpus")};
    r = run_stun(args);
    QVERIFY2(r.code == 0, qPrintable(r.out + r.err));
    QVERIFY2(r.out.contains("pretrain trained in"), qPrintable(r.out));
    const QString pretrained = QFileInfo(path("pre/pretrain/best.pt")).absoluteFilePath();
    QVERIFY(QFile::exists(pretrained));
    const QJsonObject teacher =
        QJsonDocument::fromJson(slurp(path("pre/seed1/teacher/best.pt.json")).toUtf8()).object();
    QCOMPARE(teacher["pretrained"].toString(), pretrained);
    const QJsonObject student =
        QJsonDocument::fromJson(slurp(path("pre/seed1/student/best.pt.json")).toUtf8()).object();
    QVERIFY2(student["init"].toString().contains(pretrained),
             qPrintable(student["init"].toString()));
    r = run_stun(args);
    QVERIFY2(r.code == 0, qPrintable(r.out + r.err));
    QVERIFY2(r.out.contains("pretrain: reused"), qPrintable(r.out));
    QVERIFY(!r.out.contains("trained in"));
    r = run_stun(QStringList(args) << "--pretrain-seed"
                                   << "7");
    QVERIFY(r.code != 0);
    QVERIFY2(r.err.contains("pretrain") && r.err.contains("other settings"), qPrintable(r.err));
  }

  void baselineFromATeacher() {
    const Result r = run_stun({"train-baseline", "--method", "mc-dropout", "--data", path("city"),
                               "--out", path("mc"), "--teacher", path("exp/seed1/teacher/best.pt"),
                               "--preset", "tiny", "--set", "epochs=1", "--max-steps", "2"});
    QVERIFY2(r.code == 0, qPrintable(r.out + r.err));
    QVERIFY(QFile::exists(path("mc/best.pt")));
  }

  void badInvocations() {
    Result r = run_stun({"experiment", "table2", "--data", path("city"), "--out", path("x")});
    QVERIFY(r.code != 0);
    QVERIFY(r.err.contains("table1"));
    r = run_stun({"experiment", "table1", "--data", path("nowhere"), "--out", path("x")});
    QVERIFY(r.code != 0);
    QVERIFY(r.err.contains("nowhere"));
    r = run_stun(
        {"train-baseline", "--method", "dropconnect", "--data", path("city"), "--out", path("y")});
    QVERIFY(r.code != 0);
    QVERIFY(r.err.contains("dropconnect"));
    r = run_stun({"train-baseline", "--method", "pfe", "--data", path("city"), "--out", path("y")});
    QVERIFY(r.code != 0);
    QVERIFY(r.err.contains("--teacher"));
    // mc-dropout / btl start from --teacher's weights: a missing file is named.
    r = run_stun({"train-baseline", "--method", "btl", "--data", path("city"), "--out", path("z"),
                  "--teacher", path("nowhere.pt"), "--preset", "tiny"});
    QVERIFY(r.code != 0);
    QVERIFY2(r.err.contains("nowhere.pt"), qPrintable(r.err));
    QVERIFY(!QFile::exists(path("z/best.pt")));
  }
};

QTEST_GUILESS_MAIN(ExperimentCliTest)
#include "experiment_cli_test.moc"
