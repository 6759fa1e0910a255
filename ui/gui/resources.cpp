#include "ui/gui/resources.h"

#include <QCoreApplication>
#include <QDir>
#include <QFile>
#include <QFileInfo>

#include "core/jobs/library_versions.h"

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
  QString rows = QString("<tr><td>Qt</td><td>%1</td></tr>").arg(qVersion());
  for (const auto& [name, version] : library_versions())
    rows += QString("<tr><td>%1</td><td>%2</td></tr>")
                .arg(QString::fromStdString(name).toHtmlEscaped(),
                     QString::fromStdString(version).toHtmlEscaped());
  text.replace("%LIBRARIES%", rows);
  return text;
}

QString user_guide(QStringList* searched) {
  // From bin/stun-full or libexec/stun/stun-full to the prefix's share/doc;
  // from build/app to build/docs/html.
  const QDir exe(QCoreApplication::applicationDirPath());
  QStringList places{exe.filePath("../share/doc/stun-studio/html/index.html"),
                     exe.filePath("../../share/doc/stun-studio/html/index.html"),
                     exe.filePath("../docs/html/index.html")};
#ifdef STUN_INSTALL_DOCDIR
  places << QString(STUN_INSTALL_DOCDIR "/html/index.html");
#endif
  for (QString& p : places) p = QDir::cleanPath(p);
  places.removeDuplicates();
  if (searched != nullptr) *searched = places;
  for (const QString& p : places)
    if (QFileInfo(p).isFile()) return p;
  return {};
}

}  // namespace stun::ui
