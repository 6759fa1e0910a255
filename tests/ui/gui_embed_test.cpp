// The GUI's LibTorch jobs on the tiny city. "Embed dataset + checkpoints": a
// small untrained network saved as a checkpoint embeds the city in the
// background, the run file is written and opened under the checkpoint's
// name. "Train a teacher": two short epochs, their curves drawn live in the
// Training view. Compiled with QT_NO_KEYWORDS (LibTorch defines `slots`).

#include <QApplication>
#include <QChart>
#include <QLineSeries>
#include <QSignalSpy>
#include <QTabWidget>
#include <QTemporaryDir>
#include <QtTest>

#include <filesystem>

#include "core/model/stun_net.h"
#include "core/train/model_file.h"
#include "tests/ui/city_run.h"
#include "ui/gui/figure_view.h"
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
    ui::EmbedRequest request;
    request.structure = structure;
    request.checkpoints = {checkpoint};
    request.out = root / "embedded.h5";
    QVERIFY(w.embed(request));
    for (int i = 0; i < 1200 && loaded.isEmpty() && messages.isEmpty(); ++i) loaded.wait(100);
    QVERIFY2(messages.isEmpty(), qPrintable(messages.join("\n")));
    QCOMPARE(loaded.count(), 1);
    QVERIFY(fs::exists(request.out));
    const ui::Session* s = w.session();
    QVERIFY(s);
    QCOMPARE(s->methods.size(), size_t(1));
    QCOMPARE(s->methods.front().name, QString("tiny-student"));
    QVERIFY(s->methods.front().eval->has_uncertainty);
    QCOMPARE(s->run.dataset.num_queries(), int64_t(120));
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
    ui::TrainRequest request;
    request.data = root / "city";
    request.out_dir = root / "teacher";
    request.preset = "tiny";
    request.epochs = 2;
    request.max_steps_per_epoch = 2;
    QVERIFY(w.train(request));
    QCOMPARE(w.tabs()->currentWidget(), static_cast<QWidget*>(w.training_view()));
    for (int i = 0; i < 1200 && done.isEmpty() && messages.isEmpty(); ++i) done.wait(100);
    QVERIFY2(messages.isEmpty(), qPrintable(messages.join("\n")));
    QCOMPARE(done.count(), 1);
    QCoreApplication::sendPostedEvents(&w);
    QCOMPARE(epochs.count(), 2);
    QCOMPARE(epochs.back().front().toInt(), 2);
    // The Training view draws the two epochs' loss.
    ui::Figure* f = w.training_view()->figure();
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
};

int main(int argc, char** argv) {
  QTemporaryDir config;
  qputenv("XDG_CONFIG_HOME", config.path().toUtf8());
  QApplication app(argc, argv);
  GuiEmbedTest test;
  return QTest::qExec(&test, argc, argv);
}

#include "gui_embed_test.moc"
