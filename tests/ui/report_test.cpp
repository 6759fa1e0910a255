// The headless report on runs from the tiny synthetic city: complete, every
// file valid (PNG not blank, SVG parses with the expected series, PDF opens,
// LaTeX compiles when a TeX system is present, index.html references only
// existing files), metrics.json equal to `stun eval --json`, and one-method,
// Ds = 0 and missing-image runs reported without a crash. Also `stun report`
// as a user runs it, with bad input.

#include <QDir>
#include <QDirIterator>
#include <QFile>
#include <QJsonDocument>
#include <QJsonObject>
#include <QProcess>
#include <QRegularExpression>
#include <QTemporaryDir>
#include <QUrl>
#include <QtTest>

#include <filesystem>

#include "core/io/run_file.h"
#include "core/jobs/derived_methods.h"
#include "core/jobs/evaluate_run.h"
#include "core/retrieval/pooled_run.h"
#include "core/util/error.h"
#include "tests/ui/city_run.h"
#include "tests/ui/figure_checks.h"
#include "ui/report/report_writer.h"

using namespace stun;
namespace fs = std::filesystem;

namespace {

QString read_all(const QString& path) {
  QFile f(path);
  return f.open(QIODevice::ReadOnly) ? QString::fromUtf8(f.readAll()) : QString();
}

struct Result {
  int code = -1;
  QString out, err;
};

Result run_stun(const QStringList& args) {
  QProcess p;
  p.start(qEnvironmentVariable("STUN_BINARY"), args);
  if (!p.waitForFinished(120000)) return {};
  return {p.exitStatus() == QProcess::NormalExit ? p.exitCode() : -1,
          QString::fromUtf8(p.readAllStandardOutput()),
          QString::fromUtf8(p.readAllStandardError())};
}

// Every src/href of index.html, decoded, relative to its folder.
QStringList references(const QString& html) {
  QStringList refs;
  static const QRegularExpression re("(?:src|href)=\"([^\"]+)\"");
  for (auto it = re.globalMatch(html); it.hasNext();) {
    refs << QUrl::fromPercentEncoding(it.next().captured(1).toUtf8());
  }
  return refs;
}

}  // namespace

class ReportTest : public QObject {
  Q_OBJECT
  QTemporaryDir dir_;
  QString city_;

  QString path(const QString& name) const { return dir_.filePath(name); }

  ui::ReportSummary report(const RunFile& run, const QString& out) {
    ui::ReportOptions opt;
    opt.out = out.toStdString();
    opt.source = "fixture";
    opt.dpi = 100;
    return ui::write_report(run, opt);
  }

  // The common checks of a finished report folder.
  void check_folder(const QString& out, const ui::ReportSummary& s) {
    for (const auto& rel : s.files) {
      const QString p = out + "/" + QString::fromStdString(rel.string());
      QVERIFY2(QFile::exists(p), qPrintable(p));
      if (p.endsWith(".png")) QVERIFY2(testing::png_grey_stddev(p) > 5.0, qPrintable(p));
      if (p.endsWith(".svg")) {
        QString error;
        QVERIFY2(testing::svg_parses(p, nullptr, &error), qPrintable(p + ": " + error));
      }
    }
    for (const char* f : {"index.html", "metrics.json", "table1.csv", "table1.md", "table1.tex"})
      QVERIFY2(QFile::exists(out + "/" + f), f);
    const QString html = read_all(out + "/index.html");
    const QStringList refs = references(html);
    QVERIFY(!refs.isEmpty());
    for (const QString& r : refs) QVERIFY2(QFile::exists(out + "/" + r), qPrintable(r));
    // No temporaries left behind.
    for (const QString& name : QDir(out + "/figures").entryList(QDir::Files))
      QVERIFY2(name.endsWith(".png") || name.endsWith(".svg") || name.endsWith(".pdf"),
               qPrintable(name));
  }

 private slots:
  void initTestCase() {
    QVERIFY(dir_.isValid());
    const QString keep = qEnvironmentVariable("STUN_REPORT_SAMPLE_DIR");
    city_ = keep.isEmpty() ? path("city") : keep + "/city";
    testing::make_tiny_city(city_.toStdString());
  }

  // With STUN_REPORT_SAMPLE_DIR set, the run file and its report are kept
  // there (how the docs' sample figures were made).
  void fullReportIsComplete() {
    const RunFile run = testing::make_city_run(city_.toStdString());
    const QString keep = qEnvironmentVariable("STUN_REPORT_SAMPLE_DIR");
    if (!keep.isEmpty()) {
      QVERIFY(QDir().mkpath(keep));
      write_run_file((keep + "/run.h5").toStdString(), run);
    }
    const QString out = keep.isEmpty() ? path("full") : keep + "/report";
    const ui::ReportSummary s = report(run, out);
    check_folder(out, s);
    QVERIFY(s.missing_images.empty());
    // 1 reliability + 2 panels + PR + cleaning + decision + 2 galleries + 2
    // query figures + 3 maps + 2 attribute scatters + 1 versus scatter + 1
    // training.
    QCOMPARE(s.num_figures, 17);
    // Figures in three formats, Table I three ways, metrics.json,
    // decisions.json, index.html, attributes.csv (the city's query tables are
    // attributes) and versus.csv.
    QCOMPARE(int(s.files.size()), 17 * 3 + 6 + 2);
    // Each uncertainty against the attribute it follows most closely.
    int scatters = 0;
    for (const auto& f : s.files) {
      const std::string n = f.filename().string();
      if (n.rfind("attribute_pixel", 0) == 0 && f.extension() == ".svg") ++scatters;
    }
    QCOMPARE(scatters, 2);
    for (const char* f :
         {"reliability_recall_1", "bins_pixel16-hs", "bins_pixel8-tex", "precision_recall",
          "query_cleaning", "decision_pr", "gallery_pixel16-hs", "queries_pixel8-tex",
          "map_pixel16", "training_pixel16-hs", "versus_pixel16-hs_pixel8-tex"}) {
      for (const char* ext : {".png", ".svg", ".pdf"})
        QVERIFY2(QFile::exists(out + "/figures/" + f + ext), f);
    }
    // The SVG draws the series of every method.
    QStringList texts;
    QVERIFY(testing::svg_parses(out + "/figures/precision_recall.svg", &texts));
    for (const char* m : {"pixel16-hs (AP", "pixel8-tex (AP", "pixel16 (AP", "recall", "precision"})
      QVERIFY2(texts.join("\n").contains(m), m);
    texts.clear();
    QVERIFY(testing::svg_parses(out + "/figures/query_cleaning.svg", &texts));
    QVERIFY(texts.join("\n").contains("pixel8-tex oracle"));
    // metrics.json is what `stun eval --json` writes.
    const std::string json = read_all(out + "/metrics.json").toStdString();
    QCOMPARE(json, evaluate_run(run).to_json().dump(2) + "\n");
    // Table I: booktabs with the best value bold; header of index.html.
    const QString tex = read_all(out + "/table1.tex");
    QVERIFY(tex.contains("\\toprule") && tex.contains("\\midrule") && tex.contains("\\bottomrule"));
    QVERIFY(tex.contains("\\textbf{"));
    QVERIFY(read_all(out + "/table1.md").contains("**"));
    // Every pair of the three methods, with rho where both are uncertain.
    const QStringList versus = read_all(out + "/versus.csv").split('\n', Qt::SkipEmptyParts);
    QCOMPARE(versus.size(), 1 + 3);
    QVERIFY(versus[1].startsWith("pixel16-hs,pixel8-tex,"));
    QVERIFY(!versus[1].endsWith(","));  // both uncertain: a rho
    const QString html = read_all(out + "/index.html");
    QVERIFY(html.contains("Method against method"));
    // The accept thresholds, on random halvings of the run's own queries:
    // both rules for every method, as stun decide writes them.
    QVERIFY(html.contains("Accepting matches with a guaranteed error rate"));
    QVERIFY(html.contains("random halvings") && html.contains("fixed-threshold"));
    const QJsonObject decisions =
        QJsonDocument::fromJson(read_all(out + "/decisions.json").toUtf8()).object();
    QCOMPARE(decisions["splits"].toInt(), 20);
    for (const char* m : {"pixel16-hs", "pixel8-tex", "pixel16"}) {
      const QJsonObject d = decisions["methods"].toObject()[m].toObject();
      QVERIFY2(d.contains("conformal") && d.contains("fixed_threshold"), m);
      const double fdr = d["conformal"].toObject()["realized_fdr"].toDouble(-1);
      QVERIFY2(fdr >= 0 && fdr <= 1, m);
    }
    for (const char* h : {"synthcity", "test", "radius", "database images", "evaluated",
                          "report date", "stun-studio", "Ds = 0", "<b>"})
      QVERIFY2(html.contains(h), h);

    if (!testing::have_program("pdfinfo")) QSKIP("pdfinfo (poppler-utils) is not installed");
    for (const QString& name : QDir(out + "/figures").entryList({"*.pdf"})) {
      QString info;
      QVERIFY2(testing::pdfinfo(out + "/figures/" + name, &info) == 0, qPrintable(name));
      QVERIFY2(info.contains(QRegularExpression("Pages:\\s+1\\n")), qPrintable(info));
    }
  }

  void latexTableCompiles() {
    if (!testing::have_program("pdflatex")) QSKIP("pdflatex is not installed");
    const RunFile run = testing::make_city_run(city_.toStdString(), {}, false);
    const QString out = path("latex");
    report(run, out);
    QFile doc(out + "/doc.tex");
    QVERIFY(doc.open(QIODevice::WriteOnly));
    doc.write(
        "\\documentclass{article}\\usepackage{booktabs}\\begin{document}"
        "\\input{table1.tex}\\end{document}\n");
    doc.close();
    QProcess p;
    p.setWorkingDirectory(out);
    p.start("pdflatex", {"-interaction=nonstopmode", "-halt-on-error", "doc.tex"});
    QVERIFY(p.waitForFinished(60000));
    QVERIFY2(p.exitCode() == 0, p.readAllStandardOutput().constData());
    QVERIFY(QFile::exists(out + "/doc.pdf"));
  }

  void oneMethod() {
    const RunFile run = testing::make_city_run(city_.toStdString(), {"pixel8-tex"}, false);
    const QString out = path("one");
    const ui::ReportSummary s = report(run, out);
    check_folder(out, s);
    // reliability, panel, PR, cleaning, decision, gallery, queries, map,
    // attribute scatter
    QCOMPARE(s.num_figures, 9);
    QVERIFY(s.notes.empty());
  }

  // A run pooled from two cities: each city's Table I beside the pool's,
  // in metrics.json and index.html; the query attributes' correlations.
  void pooledCitiesAndAttributes() {
    const RunFile one = testing::make_city_run(city_.toStdString(), {"pixel8-tex"}, false);
    const RunFile run = pool_runs({{"cph", one}, {"sf", one}});
    const QString out = path("pooled");
    const ui::ReportSummary s = report(run, out);
    check_folder(out, s);
    for (const char* f : {"table1_cph.csv", "table1_sf.csv", "attributes.csv"})
      QVERIFY2(QFile::exists(out + "/" + f), f);
    // The same images in both cities: each city's table is the pool's.
    QCOMPARE(read_all(out + "/table1_cph.csv"), read_all(out + "/table1.csv"));
    const QString html = read_all(out + "/index.html");
    QVERIFY(html.contains("<h2>Each city alone</h2>") && html.contains("<h3>sf</h3>"));
    QVERIFY(html.contains("Uncertainty and the query attributes"));
    QVERIFY(html.contains("<td>city=sf</td>"));
    QVERIFY(read_all(out + "/metrics.json").contains("\"cities\""));
    QVERIFY(read_all(out + "/attributes.csv")
                .startsWith("attribute,queries,spearman_pixel8-tex\nheading_deg"));
  }

  // Derived methods (stun report adds them by default): every figure of a
  // learned variance, the decision curves, and Table I's rows.
  void derivedMethodsGetEveryFigure() {
    RunFile run = testing::make_city_run(city_.toStdString(), {}, false);
    QVERIFY(add_derived_methods(run, {}).empty());
    const QString out = path("derived");
    const ui::ReportSummary s = report(run, out);
    check_folder(out, s);
    // 1 reliability + 5 panels + PR + cleaning + decision + 5 galleries + 5
    // query figures + 6 maps + 5 attribute scatters + 4 versus scatters (the
    // first uncertainty against each other one).
    QCOMPARE(s.num_figures, 34);
    for (const char* f : {"bins_pixel16_sue", "gallery_pixel16_pa", "map_pixel16_l2"})
      QVERIFY2(QFile::exists(out + "/figures/" + f + ".png"), f);
    QStringList texts;
    QVERIFY(testing::svg_parses(out + "/figures/decision_pr.svg", &texts));
    for (const char* m : {"pixel16:sue (AUC-PR", "pixel16-hs (AUC-PR", "recall", "precision"})
      QVERIFY2(texts.join("\n").contains(m), m);
    const QString md = read_all(out + "/table1.md");
    QVERIFY(md.contains("pixel16:pa"));
    QVERIFY(md.contains("AUC-PR / AUROC / R@100%P / EP"));
    QVERIFY(md.contains("top-1 distance"));  // pixel16's own decision, marked
    const QString json = read_all(out + "/metrics.json");
    QVERIFY(json.contains("\"derived_from\": \"pixel16\""));
  }

  // Faults: a 300-character method name still fits the file system; a run
  // with no method fails before a folder exists; a write that fails midway
  // takes the report's new files with it; a killed report's temporaries go.
  void faultsLeaveNoHalfReport() {
    RunFile run = testing::make_city_run(city_.toStdString(), {"pixel16"}, false);
    run.methods.front().name = std::string(300, 'm');
    for (auto& t : run.training) t.name = run.methods.front().name;
    const QString longname = path("long");
    const ui::ReportSummary s = report(run, longname);
    check_folder(longname, s);
    for (const auto& f : s.files) QVERIFY(f.filename().string().size() <= 255);
    QCOMPARE(ui::file_stem(std::string(300, 'm')).size(), ui::kMaxStem);
    QVERIFY(ui::file_stem(std::string(300, 'm')) != ui::file_stem(std::string(301, 'm')));

    RunFile empty = run;
    empty.methods.clear();
    const QString none = path("no-methods");
    QVERIFY_THROWS_EXCEPTION(StunError, report(empty, none));
    QVERIFY(!QFileInfo::exists(none));

    // precision_recall.png cannot be written (a folder is in its place).
    const QString broken = path("broken");
    QVERIFY(QDir().mkpath(broken + "/figures/precision_recall.png/in-the-way"));
    QFile keep(broken + "/notes.txt");
    QVERIFY(keep.open(QIODevice::WriteOnly));
    keep.write("mine\n");
    keep.close();
    QVERIFY_THROWS_EXCEPTION(StunError, report(run, broken));
    QStringList left;
    for (QDirIterator it(broken, QDir::Files | QDir::Hidden, QDirIterator::Subdirectories);
         it.hasNext();)
      left << QDir(broken).relativeFilePath(it.next());
    QCOMPARE(left, QStringList{"notes.txt"});  // the user's file stays, nothing of the report

    // A killed writer's temporary goes; a live process's stays.
    const QString stale = path("stale");
    QVERIFY(QDir().mkpath(stale + "/figures"));
    const QString dead = stale + "/figures/.map_pixel16.png.tmp-2147483000-0";
    const QString live =
        stale + QString("/.index.html.tmp-%1-7").arg(QCoreApplication::applicationPid());
    for (const QString& f : {dead, live}) {
      QFile t(f);
      QVERIFY(t.open(QIODevice::WriteOnly));
      t.write("half");
    }
    report(run, stale);
    QVERIFY(!QFileInfo::exists(dead));
    QVERIFY(QFileInfo::exists(live));
    QFile::remove(live);
  }

  // Ds = 0: the report says there is no calibration instead of empty axes.
  void noVariance() {
    const RunFile run = testing::make_city_run(city_.toStdString(), {"pixel16"}, false);
    const QString out = path("ds0");
    const ui::ReportSummary s = report(run, out);
    check_folder(out, s);
    QCOMPARE(s.num_figures, 2);  // PR and map
    QVERIFY(!QFile::exists(out + "/figures/reliability_recall_1.png"));
    QVERIFY(!QFile::exists(out + "/figures/query_cleaning.png"));
    const QString html = read_all(out + "/index.html");
    QVERIFY(html.contains("no calibration figures"));
    QVERIFY(html.contains("Ds = 0"));
  }

  // Missing images: placeholders, listed in the report.
  void missingImages() {
    RunFile run = testing::make_city_run(city_.toStdString(), {"pixel16-hs", "pixel16"}, false);
    run.dataset.q_root = path("no-such-folder").toStdString();
    const QString out = path("missing");
    const ui::ReportSummary s = report(run, out);
    check_folder(out, s);
    QCOMPARE(int(s.missing_images.size()),
             int(run.dataset.q_images.size()) - int(evaluate_run(run).info.num_culled));
    const QString html = read_all(out + "/index.html");
    QVERIFY(html.contains("Missing images"));
    QVERIFY(html.contains(QString::fromStdString(s.missing_images.front())));
    QVERIFY(testing::png_grey_stddev(out + "/figures/gallery_pixel16-hs.png") > 5.0);
  }

  void commandLine() {
    const RunFile run = testing::make_city_run(city_.toStdString(), {"pixel16-hs", "pixel16"});
    write_run_file(path("run.h5").toStdString(), run);
    Result r = run_stun({"report", path("run.h5"), "--out", path("cli"), "--methods", "pixel16-hs",
                         "--metric", "mAP@1", "--bins", "5", "--dpi", "72"});
    QVERIFY2(r.code == 0, qPrintable(r.err));
    QVERIFY(r.out.contains("index.html"));
    QVERIFY(QFile::exists(path("cli/figures/reliability_map_1.png")));
    QVERIFY(!QFile::exists(path("cli/figures/map_pixel16.png")));
    const QString json = read_all(path("cli/metrics.json"));
    QVERIFY(json.contains("pixel16-hs") && !json.contains("\"pixel16\""));
    Result e = run_stun({"eval", path("run.h5"), "--methods", "pixel16-hs", "--bins", "5", "--json",
                         path("cli_eval.json")});
    QVERIFY2(e.code == 0, qPrintable(e.err));
    QCOMPARE(json, read_all(path("cli_eval.json")));

    r = run_stun({"report", "--help"});
    QCOMPARE(r.code, 0);
    QVERIFY(r.out.contains("--metric"));
    r = run_stun({"--help"});
    QVERIFY(r.out.contains("report"));
  }

  void badInput_data() {
    QTest::addColumn<QStringList>("args");
    QTest::addColumn<QString>("message");
    QTest::newRow("missing file") << QStringList{"report", path("nope.h5"), "--out", path("b1")}
                                  << path("nope.h5");
    QTest::newRow("not a run file")
        << QStringList{"report", path("text.h5"), "--out", path("b2")} << path("text.h5");
    QTest::newRow("unknown method")
        << QStringList{"report", path("run.h5"), "--out", path("b3"), "--methods", "zzz"} << "zzz";
    QTest::newRow("bad metric") << QStringList{"report",   path("run.h5"), "--out",
                                               path("b4"), "--metric",     "r@x"}
                                << "r@x";
    QTest::newRow("no out") << QStringList{"report", path("run.h5")} << "--out";
  }
  void badInput() {
    QFETCH(QStringList, args);
    QFETCH(QString, message);
    QFile text(path("text.h5"));
    QVERIFY(text.open(QIODevice::WriteOnly));
    text.write("not hdf5\n");
    text.close();
    if (!QFile::exists(path("run.h5")))
      write_run_file(path("run.h5").toStdString(),
                     testing::make_city_run(city_.toStdString(), {"pixel16-hs"}, false));
    const Result r = run_stun(args);
    QCOMPARE(r.code, 1);
    QVERIFY2(r.err.contains(message), qPrintable(r.err));
    const int out = int(args.indexOf("--out"));
    if (out >= 0) QVERIFY(!QFile::exists(args.at(out + 1) + "/index.html"));
  }
};

QTEST_MAIN(ReportTest)
#include "report_test.moc"
