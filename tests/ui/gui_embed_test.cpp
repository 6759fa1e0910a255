// The GUI's LibTorch jobs on the tiny city. "Embed dataset + checkpoints": a
// small untrained network saved as a checkpoint embeds the city in the
// background, the run file is written and opened under the checkpoint's
// name; every method kind (MC Dropout passes, PFE by L2 and by MLS) with the
// options dialog. "Train a model": a teacher's two short epochs, their curves
// drawn live in the Training view; a STUN student from it, cancelled, resumed
// and added to the open run; BTL. A failed job before a successful one
// leaves nothing behind.
// Compiled with QT_NO_KEYWORDS (LibTorch defines `slots`).

#include <QApplication>
#include <QChart>
#include <QDialog>
#include <QLabel>
#include <QLineSeries>
#include <QSignalSpy>
#include <QSpinBox>
#include <QTabWidget>
#include <QTemporaryDir>
#include <QTimer>
#include <QtTest>

#include <filesystem>
#include <fstream>

#include "core/io/run_file.h"
#include "core/jobs/train_job.h"
#include "core/model/stun_net.h"
#include "core/train/model_file.h"
#include "tests/ui/city_run.h"
#include "ui/gui/figure_view.h"
#include "ui/gui/job_status_bar.h"
#include "ui/gui/main_window.h"
#include "ui/gui/message.h"
#include "ui/gui/session.h"

using namespace stun;
namespace fs = std::filesystem;

class GuiEmbedTest : public QObject {
  Q_OBJECT
  QTemporaryDir dir_;

 private Q_SLOTS:
  void embedsAndOpensTheRun() {
    QVERIFY(dir_.isValid());
    const fs::path root = dir_.path().toStdString();
    const fs::path structure = testing::make_tiny_city(root / "city");
    torch::manual_seed(5);
    PlaceNetOptions o;
    o.arch = BackboneArch::kSmall;
    o.has_variance = true;
    PlaceNet net(o);
    ModelInfo info;
    info.net = net->options();
    info.input_size = 48;
    info.kind = "stun";
    const fs::path checkpoint = root / "tiny-student.pt";
    save_model(net, info, checkpoint, {});

    QStringList messages;
    ui::set_message_hook([&](ui::MessageKind, const QString& t, const QString& text) {
      messages << t + ": " + text;
    });
    ui::MainWindow w;
    QSignalSpy loaded(&w, &ui::MainWindow::session_loaded);
    // First an embedding that fails (its structure file is missing) into A:
    // nothing of it may linger to open A or block the next job.
    EmbedRequest failing;
    failing.structure = root / "nowhere/synthcity_test.mat";
    failing.checkpoints = {checkpoint};
    failing.out = root / "A.h5";
    QVERIFY(w.embed(failing));
    for (int i = 0; i < 600 && messages.isEmpty(); ++i) QTest::qWait(20);
    QCOMPARE(messages.size(), 1);
    QVERIFY2(
        messages.front().startsWith("Embedding failed") && messages.front().contains("nowhere"),
        qPrintable(messages.front()));
    messages.clear();
    EmbedRequest request;
    request.structure = structure;
    request.checkpoints = {checkpoint};
    request.out = root / "embedded.h5";
    QVERIFY(w.embed(request));
    for (int i = 0; i < 1200 && loaded.isEmpty() && messages.isEmpty(); ++i) loaded.wait(100);
    QVERIFY2(messages.isEmpty(), qPrintable(messages.join("\n")));
    QCOMPARE(loaded.count(), 1);
    QVERIFY(fs::exists(request.out));
    QVERIFY(!fs::exists(failing.out));
    const ui::Session* s = w.session();
    QVERIFY(s);
    QCOMPARE(s->path, request.out);  // B, not A
    QCOMPARE(s->methods.size(), size_t(1));
    QCOMPARE(s->methods.front().name, QString("tiny-student"));
    QVERIFY(s->methods.front().eval->has_uncertainty);
    QCOMPARE(s->run.dataset.num_queries(), int64_t(120));
    ui::set_message_hook({});
  }

  // The GUI finds a structure file's image folders by the rule `stun embed`
  // uses, and a structure file without them is an error naming the file and
  // both places it looked, not a run of missing images.
  void embeddingNeedsTheImageFolders() {
    const fs::path root = dir_.path().toStdString();
    const fs::path lone = root / "lone/synthcity_test.mat";
    fs::create_directories(lone.parent_path());
    fs::copy_file(root / "city/structure/synthcity_test.mat", lone,
                  fs::copy_options::overwrite_existing);
    QStringList messages;
    ui::set_message_hook([&](ui::MessageKind, const QString& t, const QString& text) {
      messages << t + ": " + text;
    });
    ui::MainWindow w;
    EmbedRequest request;
    request.structure = lone;
    request.checkpoints = {root / "tiny-student.pt"};
    request.out = root / "lone.h5";
    QVERIFY(w.embed(request));
    for (int i = 0; i < 600 && messages.isEmpty(); ++i) QTest::qWait(20);
    QCOMPARE(messages.size(), 1);
    const QString m = messages.front();
    QVERIFY2(m.startsWith("Embedding failed") && m.contains("lone/synthcity_test.mat") &&
                 m.contains("no 'database' image folder") && m.contains("--db-root"),
             qPrintable(m));
    QVERIFY(!fs::exists(request.out));
    // Given folders are used as they are: the city's own images.
    messages.clear();
    request.db_root = root / "city/database";
    request.q_root = root / "city/queries";
    QSignalSpy loaded(&w, &ui::MainWindow::session_loaded);
    QVERIFY(w.embed(request));
    for (int i = 0; i < 1200 && loaded.isEmpty() && messages.isEmpty(); ++i) loaded.wait(100);
    QVERIFY2(messages.isEmpty(), qPrintable(messages.join("\n")));
    QCOMPARE(loaded.count(), 1);
    QCOMPARE(QString::fromStdString(w.session()->run.dataset.db_root),
             QString::fromStdString(request.db_root.string()));
    ui::set_message_hook({});
  }

  // Every method kind through the GUI's embedding: an MC Dropout checkpoint
  // with the chosen number of passes (Ds = D from the passes' spread), a PFE
  // checkpoint twice (by L2 and, as pfe_mls, ranked by MLS), the methods
  // named after the folders of their best.pt as `stun experiment` lays them
  // out. The options dialog sets passes and the MLS choice.
  void embedsEveryMethodKind() {
    const fs::path root = dir_.path().toStdString();
    const fs::path structure = root / "city/structure/synthcity_test.mat";
    QVERIFY(fs::exists(structure));
    torch::manual_seed(6);
    PlaceNetOptions mc;
    mc.arch = BackboneArch::kSmall;
    mc.dropout_p = 0.2;
    PlaceNet mc_net(mc);
    ModelInfo mc_info;
    mc_info.net = mc;
    mc_info.input_size = 48;
    mc_info.kind = "mc_dropout";
    fs::create_directories(root / "mc_dropout");
    fs::create_directories(root / "pfe");
    save_model(mc_net, mc_info, root / "mc_dropout/best.pt", {});
    PlaceNetOptions pfe;
    pfe.arch = BackboneArch::kSmall;
    pfe.has_variance = true;
    pfe.variance_activation = VarianceActivation::kSoftplus;
    PlaceNet pfe_net(pfe);
    ModelInfo pfe_info;
    pfe_info.net = pfe;
    pfe_info.input_size = 48;
    pfe_info.kind = "pfe";
    save_model(pfe_net, pfe_info, root / "pfe/best.pt", {});

    QStringList messages;
    ui::set_message_hook([&](ui::MessageKind, const QString& t, const QString& text) {
      messages << t + ": " + text;
    });
    ui::MainWindow w;
    EmbedRequest request;
    request.structure = structure;
    request.checkpoints = {root / "mc_dropout/best.pt", root / "pfe/best.pt", root / "pfe/best.pt"};
    request.out = root / "kinds.h5";
    const auto plan = plan_embedding(request);
    QCOMPARE(plan.size(), size_t(5));
    QCOMPARE(plan[0].name, std::string("mc_dropout"));
    QCOMPARE(plan[1].name, std::string("pfe"));
    QCOMPARE(plan[2].name, std::string("pfe_mls"));
    QVERIFY(plan[2].mls);
    QCOMPARE(plan[3].name, std::string("pfe_2"));  // the same file twice: unique names
    QCOMPARE(plan[4].name, std::string("pfe_2_mls"));
    request.checkpoints.pop_back();

    // The dialog: 3 passes, MLS kept on.
    QTimer::singleShot(0, [] {
      QWidget* d = QApplication::activeModalWidget();
      QVERIFY(d);
      auto* passes = d->findChild<QSpinBox*>("embed_mc_passes");
      QVERIFY(passes && passes->isEnabled());
      QCOMPARE(passes->value(), 40);
      passes->setValue(3);
      QVERIFY(d->findChild<QLabel*>("embed_methods")->text().contains("pfe_mls"));
      qobject_cast<QDialog*>(d)->accept();
    });
    QVERIFY(w.choose_embedding_options(request));
    QCOMPARE(request.mc_passes, 3);
    QVERIFY(request.pfe_by_mls);

    QSignalSpy loaded(&w, &ui::MainWindow::session_loaded);
    QVERIFY(w.embed(request));
    for (int i = 0; i < 1200 && loaded.isEmpty() && messages.isEmpty(); ++i) loaded.wait(100);
    QVERIFY2(messages.isEmpty(), qPrintable(messages.join("\n")));
    QCOMPARE(loaded.count(), 1);
    const ui::Session* s = w.session();
    QVERIFY(s);
    QCOMPARE(s->methods.size(), size_t(3));
    QVERIFY(s->methods[size_t(s->method_index("pfe_mls"))].eval->has_uncertainty);
    QVERIFY(s->methods[size_t(s->method_index("mc_dropout"))].eval->has_uncertainty);
    const RunFile run = read_run_file(request.out);
    const MethodRecord* m = run.find_method("mc_dropout");
    QVERIFY(m);
    QCOMPARE(m->kind, std::string("mc_dropout"));
    QCOMPARE(m->q_sigma_sq.cols, m->q_mu.cols);  // Ds = D: the passes' variance
    double spread = 0;
    for (float v : m->q_sigma_sq.data) spread = std::max(spread, double(v));
    QVERIFY(spread > 0);  // the passes differ
    const MethodRecord* l2 = run.find_method("pfe");
    const MethodRecord* mls = run.find_method("pfe_mls");
    QVERIFY(l2 && mls);
    QCOMPARE(mls->kind, std::string("pfe_mls"));
    QCOMPARE(mls->q_mu.data, l2->q_mu.data);  // embedded once, ranked twice
    QVERIFY(mls->notes.find("mutual likelihood") != std::string::npos);
    ui::set_message_hook({});
  }

  void trainsWithLiveCurves() {
    const fs::path root = dir_.path().toStdString();
    QStringList messages;
    ui::set_message_hook([&](ui::MessageKind, const QString& t, const QString& text) {
      messages << t + ": " + text;
    });
    ui::MainWindow w;
    QSignalSpy epochs(&w, &ui::MainWindow::training_epoch);
    QSignalSpy done(&w, &ui::MainWindow::training_finished);
    // A training that fails (no dataset there) first: the successful one
    // after it must report its end once, not twice.
    TrainRequest failing;
    failing.data = root / "no-such-dataset";
    failing.out_dir = root / "failed-teacher";
    QVERIFY(w.train(failing));
    for (int i = 0; i < 600 && messages.isEmpty(); ++i) QTest::qWait(20);
    QCOMPARE(messages.size(), 1);
    QVERIFY2(messages.front().startsWith("Training failed") &&
                 messages.front().contains("no-such-dataset"),
             qPrintable(messages.front()));
    messages.clear();
    TrainRequest request;
    request.data = root / "city";
    request.out_dir = root / "teacher";
    request.preset = "tiny";
    request.epochs = 2;
    request.max_steps_per_epoch = 2;
    QVERIFY(w.train(request));
    QCOMPARE(w.tabs()->currentWidget(), static_cast<QWidget*>(w.figure_view("training")));
    for (int i = 0; i < 1200 && done.isEmpty() && messages.isEmpty(); ++i) done.wait(100);
    QVERIFY2(messages.isEmpty(), qPrintable(messages.join("\n")));
    QCOMPARE(done.count(), 1);
    QCoreApplication::sendPostedEvents(&w);
    QTest::qWait(50);
    QCOMPARE(done.count(), 1);
    QCOMPARE(done.front().front().toString(), QString::fromStdString(request.out_dir.string()));
    QCOMPARE(epochs.count(), 2);
    QCOMPARE(epochs.back().front().toInt(), 2);
    // The Training view draws the two epochs' loss.
    ui::Figure* f = w.figure_view("training")->figure();
    QVERIFY(f);
    QChart* loss = f->chart("loss");
    QVERIFY(loss);
    QLineSeries* line = nullptr;
    for (QAbstractSeries* s : loss->series())
      if (s->name() == "loss") line = qobject_cast<QLineSeries*>(s);
    QVERIFY(line);
    QCOMPARE(line->count(), 2);
    QVERIFY(fs::exists(request.out_dir / "best.pt"));
    ui::set_message_hook({});
  }

  // Every trainer live: a STUN student from the teacher trained above, its
  // live curves with the validation ECE, cancelled after an epoch and
  // resumed, then added to the open run; BTL through the teacher's loop.
  void trainsEveryMethodLiveAndAddsToTheRun() {
    const fs::path root = dir_.path().toStdString();
    QVERIFY(fs::exists(root / "teacher" / "best.pt"));
    QStringList messages;
    ui::set_message_hook([&](ui::MessageKind, const QString& t, const QString& text) {
      messages << t + ": " + text;
    });
    ui::MainWindow w;
    QSignalSpy loaded(&w, &ui::MainWindow::session_loaded);
    QVERIFY(w.open_file(QString::fromStdString((root / "embedded.h5").string())));
    for (int i = 0; i < 600 && loaded.isEmpty(); ++i) loaded.wait(100);
    QCOMPARE(loaded.count(), 1);
    const size_t before = w.session()->run.methods.size();
    QSignalSpy epochs(&w, &ui::MainWindow::training_epoch);
    QSignalSpy done(&w, &ui::MainWindow::training_finished);
    QSignalSpy added(&w, &ui::MainWindow::result_added);
    auto idle = [&] {
      for (int i = 0; i < 1200 && w.job_status()->busy(); ++i) QTest::qWait(50);
      return !w.job_status()->busy();
    };
    // A student without its teacher is refused with a message saying so.
    TrainRequest orphan;
    orphan.method = "student";
    orphan.data = root / "city";
    orphan.out_dir = root / "orphan";
    QVERIFY(w.train(orphan));
    QVERIFY(idle());
    QCOMPARE(messages.size(), 1);
    QVERIFY2(messages.front().contains("teacher"), qPrintable(messages.front()));
    messages.clear();
    // The live curves carry the student's validation ECE.
    bool saw_ece = false;
    connect(&w, &ui::MainWindow::training_epoch, this, [&] {
      ui::Figure* f = w.figure_view("training")->figure();
      QChart* c = f ? f->chart("metrics") : nullptr;
      if (!c) return;
      for (QAbstractSeries* s : c->series()) saw_ece |= s->name() == "validation ECE r@1";
    });
    TrainRequest r;
    r.method = "student";
    r.data = root / "city";
    r.teacher = root / "teacher" / "best.pt";
    r.out_dir = root / "student";
    r.preset = "tiny";
    r.epochs = 3;
    r.max_steps_per_epoch = 2;
    QVERIFY(w.train(r, true));
    for (int i = 0; i < 1200 && epochs.isEmpty() && messages.isEmpty(); ++i) epochs.wait(100);
    QVERIFY2(messages.isEmpty(), qPrintable(messages.join("\n")));
    QVERIFY(!epochs.isEmpty());
    w.jobs()->cancel();
    QVERIFY(idle());
    QCOMPARE(done.count(), 0);  // cancelled: not finished, nothing added
    QCOMPARE(added.count(), 0);
    QVERIFY(messages.isEmpty());
    QVERIFY(fs::exists(r.out_dir / "last.pt"));
    QVERIFY(saw_ece);
    const int first = epochs.count();
    r.resume = true;
    QVERIFY(w.train(r, true));
    for (int i = 0; i < 1200 && loaded.count() < 2 && messages.isEmpty(); ++i) loaded.wait(100);
    QVERIFY2(messages.isEmpty(), qPrintable(messages.join("\n")));
    QCOMPARE(done.count(), 1);
    // Resumed after the epochs already done: three in all, none twice (a
    // restart from scratch would train three more).
    QVERIFY(epochs.count() - first >= 1);
    QVERIFY(epochs.count() <= 3);
    QCOMPARE(added.count(), 1);
    QCOMPARE(added.front().front().toStringList(), QStringList{"student"});
    QCOMPARE(loaded.count(), 2);
    const MethodRecord* m = w.session()->run.find_method("student");
    QVERIFY(m);
    QCOMPARE(m->kind, std::string("stun"));
    QVERIFY(m->q_sigma_sq.cols > 0);
    QCOMPARE(w.session()->run.methods.size(), before + 1);
    QCOMPARE(w.session()->run.dataset.num_queries(), int64_t(120));
    // BTL: the teacher's loop with its own loss and head.
    TrainRequest btl;
    btl.method = "btl";
    btl.data = root / "city";
    btl.out_dir = root / "btl";
    btl.preset = "tiny";
    btl.epochs = 1;
    btl.max_steps_per_epoch = 2;
    QVERIFY(w.train(btl));
    QVERIFY(idle());
    QVERIFY2(messages.isEmpty(), qPrintable(messages.join("\n")));
    QCOMPARE(done.count(), 2);
    QVERIFY(fs::exists(btl.out_dir / "best.pt"));
    std::ifstream side(sidecar_path(btl.out_dir / "best.pt"));
    QVERIFY(nlohmann::json::parse(side).value("kind", std::string()) == "btl");
    ui::set_message_hook({});
  }
};

int main(int argc, char** argv) {
  QTemporaryDir config;
  qputenv("XDG_CONFIG_HOME", config.path().toUtf8());
  QApplication app(argc, argv);
  GuiEmbedTest test;
  return QTest::qExec(&test, argc, argv);
}

#include "gui_embed_test.moc"
