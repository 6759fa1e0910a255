// The GUI's "Embed dataset + checkpoints": a small untrained network saved
// as a checkpoint embeds the tiny city in the background, the run file is
// written and opened, and its method carries the checkpoint's name. Compiled
// with QT_NO_KEYWORDS (LibTorch defines `slots`).

#include <QApplication>
#include <QSignalSpy>
#include <QTemporaryDir>
#include <QtTest>

#include <filesystem>

#include "core/model/stun_net.h"
#include "core/train/model_file.h"
#include "tests/ui/city_run.h"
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
};

int main(int argc, char** argv) {
  QTemporaryDir config;
  qputenv("XDG_CONFIG_HOME", config.path().toUtf8());
  QApplication app(argc, argv);
  GuiEmbedTest test;
  return QTest::qExec(&test, argc, argv);
}

#include "gui_embed_test.moc"
