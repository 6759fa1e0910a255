// The window's geometric verification and accept rule, through its
// widgets on the tiny synthetic city (offscreen): Methods > Verify runs the
// job and reopens the run with METHOD:inliers and METHOD:rerank; the pair
// view's captions carry the stored inlier counts and its "Matches..."
// window draws the pair and recomputes the same count the run stores; the
// Accept tab decides per method, cross-fitted without a calibration run and
// calibrated with one, and selects the accepted queries in the browser.

#include <QComboBox>
#include <QDoubleSpinBox>
#include <QLabel>
#include <QMenu>
#include <QPushButton>
#include <QSignalSpy>
#include <QTableWidget>
#include <QTemporaryDir>
#include <QtTest>

#include <filesystem>

#include "core/io/run_file.h"
#include "core/jobs/decide.h"
#include "core/jobs/verify_job.h"
#include "tests/ui/city_run.h"
#include "ui/gui/job_dialogs.h"
#include "ui/gui/main_window.h"
#include "ui/gui/match_window.h"
#include "ui/gui/message.h"
#include "ui/gui/pair_view.h"
#include "ui/gui/query_selection.h"
#include "ui/gui/session.h"
#include "ui/gui/view_state.h"

using namespace stun;
namespace fs = std::filesystem;

class GuiVerifyTest : public QObject {
  Q_OBJECT
  QTemporaryDir dir_;
  QString run_path_;
  std::unique_ptr<ui::MainWindow> w_;
  QStringList messages_;

  bool open(const QString& path) {
    QSignalSpy loaded(w_.get(), &ui::MainWindow::session_loaded);
    QSignalSpy failed(w_.get(), &ui::MainWindow::load_failed);
    if (!w_->open_file(path)) return false;
    for (int i = 0; i < 600 && loaded.isEmpty() && failed.isEmpty(); ++i) loaded.wait(100);
    return !loaded.isEmpty();
  }

  template <class T>
  T* child(const char* name) const {
    T* c = w_->findChild<T*>(name);
    if (!c) qWarning("no widget %s", name);
    return c;
  }

 private slots:
  void initTestCase() {
    QVERIFY(dir_.isValid());
    const fs::path root = dir_.path().toStdString();
    const RunFile run = testing::make_city_run(root / "city");
    run_path_ = QString::fromStdString((root / "city_run.h5").string());
    write_run_file(run_path_.toStdString(), run);
    ui::set_message_hook([this](ui::MessageKind, const QString& t, const QString& text) {
      messages_ << t + ": " + text;
    });
    w_ = std::make_unique<ui::MainWindow>();
    w_->resize(1400, 900);
    w_->show();
    QVERIFY(open(run_path_));
  }

  void cleanupTestCase() {
    w_.reset();
    ui::set_message_hook({});
  }

  void theVerifyDialogOffersTheStoredMethodsWithTheirDepth() {
    const std::vector<std::pair<std::string, int64_t>> methods{{"a", 5}, {"pixel16", 20}};
    ui::VerifyDialog d(methods);
    auto* k = d.findChild<QSpinBox*>("verify_k");
    auto* method = d.findChild<QComboBox*>("verify_method");
    QVERIFY(k && method);
    QCOMPARE(method->count(), 2);
    method->setCurrentIndex(0);
    QCOMPARE(k->maximum(), 5);
    QVERIFY(k->value() <= 5);
    method->setCurrentIndex(1);
    QCOMPARE(k->maximum(), 20);
    d.findChild<QComboBox*>("verify_features")->setCurrentText("orb");
    d.findChild<QDoubleSpinBox*>("verify_upscale")->setValue(2.0);
    const VerifyRequest r = d.request();
    QCOMPARE(r.method, std::string("pixel16"));
    QCOMPARE(r.features, std::string("orb"));
    QCOMPARE(r.upscale, 2.0);
    QVERIFY(!k->toolTip().isEmpty());
  }

  void theVerificationJobAddsTheDerivedMethods() {
    QVERIFY(w_->session()->method_index("pixel16:inliers") < 0);
    VerifyRequest r;
    r.method = "pixel16";
    r.k = 5;
    QSignalSpy loaded(w_.get(), &ui::MainWindow::session_loaded);
    QVERIFY(w_->verify_open_run(r));
    QTRY_VERIFY_WITH_TIMEOUT(!loaded.isEmpty(), 120000);
    QVERIFY2(messages_.isEmpty(), qPrintable(messages_.join("\n")));
    const ui::Session* s = w_->session();
    QVERIFY(s->run.find_verification("pixel16"));
    QCOMPARE(s->run.find_verification("pixel16")->inliers.cols, int64_t(5));
    QVERIFY(s->method_index("pixel16:inliers") >= 0);
    QVERIFY(s->method_index("pixel16:rerank") >= 0);
    // The Methods menu names the verification.
    bool listed = false;
    for (QAction* a : w_->methods_menu()->actions())
      listed = listed || a->text().contains("pixel16: top-5 verified");
    QVERIFY(listed);
  }

  void thePairViewShowsTheCountsAndTheMatchWindowRecomputesThem() {
    const ui::Session* s = w_->session();
    const int m = s->method_index("pixel16");
    emit w_->view_state()->method_requested(m);
    QTRY_COMPARE(w_->view_state()->method(), m);
    // The first query with a pair that has inliers.
    const VerificationRecord& v = *s->run.find_verification("pixel16");
    int64_t q = -1;
    for (int64_t i = 0; i < v.inliers.rows && q < 0; ++i)
      if (v.inliers(i, 0) > 0) q = i;
    QVERIFY(q >= 0);
    w_->selection()->request_current(q);
    auto* pair = w_->view_as<ui::PairView>("pair_view");
    QTRY_COMPARE(pair->query(), q);
    QVERIFY2(pair->tiles()[1]->caption().contains(QString("%1 inliers").arg(v.inliers(q, 0))),
             qPrintable(pair->tiles()[1]->caption()));
    ui::MatchWindow* mw = pair->open_matches(1);
    QVERIFY(mw);
    QVERIFY2(mw->pair().error.isEmpty(), qPrintable(mw->pair().error));
    QCOMPARE(mw->stored_inliers(), v.inliers(q, 0));
    QCOMPARE(int64_t(mw->pair().verification.inliers), v.inliers(q, 0));
    // The figure: both images side by side at 360 px, with the caption.
    QVERIFY(mw->figure().height() > 360 && mw->figure().width() > 2 * 360);
    const QImage with = mw->figure();
    mw->set_show_rejected(false);
    QVERIFY(mw->figure() != with);  // the faint lines are gone
    const QString png = dir_.filePath("matches.png");
    QVERIFY(mw->export_png(png));
    QCOMPARE(QImage(png).size(), mw->figure().size());
    mw->set_rank(2);
    QCOMPARE(mw->stored_inliers(), v.inliers(q, 1));
    QCOMPARE(int64_t(mw->pair().verification.inliers), v.inliers(q, 1));
    mw->close();
  }

  void theAcceptTabDecidesAndSelectsTheAccepted() {
    const ui::Session* s = w_->session();
    const int m = s->method_index("pixel16:inliers");
    emit w_->view_state()->method_requested(m);
    QTRY_COMPARE(w_->view_state()->method(), m);
    auto* table = child<QTableWidget>("accept_table");
    auto* alpha = child<QDoubleSpinBox>("accept_alpha");
    auto* summary = child<QLabel>("accept_summary");
    auto* calibration = child<QLabel>("accept_calibration");
    QVERIFY(table && alpha && summary && calibration);
    // No val_run.h5 beside the run: cross-fitted on its own queries.
    QVERIFY(calibration->text().contains("two halves"));
    QCOMPARE(table->rowCount(), int(s->methods.size()));
    alpha->setValue(0.3);
    QVERIFY2(summary->text().contains("at alpha 0.3"), qPrintable(summary->text()));
    // The row of the method says what decide_queries says.
    const MethodEvaluation& e = *s->methods[size_t(m)].eval;
    DecideOptions opt;
    opt.alpha = 0.3;
    const QueryDecisions d = decide_queries(e, nullptr, AcceptRule::Conformal, opt);
    int row = -1;
    for (int r = 0; r < table->rowCount(); ++r)
      if (table->item(r, 0)->text() == "pixel16:inliers") row = r;
    QVERIFY(row >= 0);
    QCOMPARE(table->item(row, 4)->text(), QString::number(d.realized_fdr, 'f', 3));
    QCOMPARE(table->item(row, 5)->text(), QString::number(d.power, 'f', 3));
    child<QPushButton>("accept_select_accepted")->click();
    QTRY_COMPARE(w_->selection()->selected(), d.accepted);

    // A calibration run beside the open one, as the demo writes: the tab
    // uses it when the run is opened again.
    fs::copy_file(run_path_.toStdString(),
                  fs::path(run_path_.toStdString()).parent_path() / "val_run.h5");
    QVERIFY(open(run_path_));
    QTRY_VERIFY(calibration->text().contains("val_run.h5"));
  }
};

QTEST_MAIN(GuiVerifyTest)
#include "gui_verify_test.moc"
