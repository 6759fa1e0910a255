#include "ui/gui/resources.h"

#include <QFile>

// Q_INIT_RESOURCE must be used outside any namespace.
static void init_stun_qrc() { Q_INIT_RESOURCE(stun); }

namespace stun::ui {
namespace {

QString read_resource(const QString& path) {
  init_resources();
  QFile f(path);
  if (!f.open(QIODevice::ReadOnly)) return {};
  return QString::fromUtf8(f.readAll());
}

}  // namespace

void init_resources() {
  static const bool done = (init_stun_qrc(), true);
  (void)done;
}

QIcon application_icon() {
  init_resources();
  QIcon icon;
  for (int size : {16, 32, 48, 64, 128, 256})
    icon.addFile(QString(":/icons/stun-studio-%1.png").arg(size), QSize(size, size));
  icon.addFile(":/icons/stun-studio.svg");
  return icon;
}

QString style_sheet() { return read_resource(":/style/stun.qss"); }

QString about_text() {
  QString text = read_resource(":/text/about.html");
  text.replace("%VERSION%", STUN_VERSION);
  text.replace("%QT_VERSION%", qVersion());
  return text;
}

}  // namespace stun::ui
