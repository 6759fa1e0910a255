#include "ui/gui/recent_files.h"

#include <QFileInfo>
#include <QMenu>
#include <QSettings>

namespace stun::ui {

RecentFiles::RecentFiles(QMenu* menu, QObject* parent) : QObject(parent), menu_(menu) {
  update_menu();
}

QStringList RecentFiles::files() const { return QSettings().value("recent").toStringList(); }

void RecentFiles::add(const QString& path) {
  QStringList r = files();
  const QString abs = QFileInfo(path).absoluteFilePath();
  r.removeAll(abs);
  r.prepend(abs);
  while (r.size() > kMax) r.removeLast();
  QSettings().setValue("recent", r);
  update_menu();
  emit changed(r);
}

void RecentFiles::update_menu() {
  const QStringList r = files();
  menu_->clear();
  for (const QString& p : r) menu_->addAction(p, this, [this, p] { emit activated(p); });
  menu_->setEnabled(!r.isEmpty());
}

}  // namespace stun::ui
