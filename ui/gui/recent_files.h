#pragma once
// The recently opened run files, kept in QSettings ("recent", newest first,
// at most eight), and the File > Open recent menu that lists them.

#include <QObject>
#include <QStringList>

QT_BEGIN_NAMESPACE
class QMenu;
QT_END_NAMESPACE

namespace stun::ui {

class RecentFiles : public QObject {
  Q_OBJECT
 public:
  static constexpr int kMax = 8;

  // Fills `menu` (owned by the caller) now and on every change.
  explicit RecentFiles(QMenu* menu, QObject* parent = nullptr);
  QStringList files() const;
  // Puts `path` (made absolute) first.
  void add(const QString& path);

 Q_SIGNALS:
  void changed(const QStringList& files);
  void activated(const QString& path);

 private:
  void update_menu();
  QMenu* menu_;
};

}  // namespace stun::ui
