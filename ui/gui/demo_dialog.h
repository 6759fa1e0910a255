#pragma once
// The log of the demo pipeline while the window runs it in the background
// (core/jobs/demo, the pipeline of `stun demo`): its stages, epochs and
// notes as they come, and Cancel, which stops it resumably.

#include <QDialog>

QT_BEGIN_NAMESPACE
class QPlainTextEdit;
class QDialogButtonBox;
QT_END_NAMESPACE

namespace stun::ui {

class DemoDialog : public QDialog {
  Q_OBJECT
 public:
  explicit DemoDialog(const QString& out_dir, QWidget* parent = nullptr);
  void append(const QString& line);
  QString log() const;
  // After the job ended: Cancel becomes Close.
  void set_ended();

 Q_SIGNALS:
  void cancel_requested();

 private:
  QPlainTextEdit* log_;
  QDialogButtonBox* buttons_;
};

}  // namespace stun::ui
