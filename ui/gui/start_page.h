#pragma once
// The page the window shows while no run file is open: what the tool does,
// one button per way in (open, embed, train, demo) and the recent run files.

#include <QStringList>
#include <QWidget>

QT_BEGIN_NAMESPACE
class QLabel;
QT_END_NAMESPACE

namespace stun::ui {

class StartPage : public QWidget {
  Q_OBJECT
 public:
  explicit StartPage(QWidget* parent = nullptr);
  // Lists `files` as links; an empty list hides the section.
  void set_recent(const QStringList& files);

 Q_SIGNALS:
  void open_requested();
  void embed_requested();
  void train_requested();
  void demo_requested();
  void recent_activated(const QString& path);

 private:
  QLabel* recent_;
};

}  // namespace stun::ui
