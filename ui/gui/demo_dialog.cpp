#include "ui/gui/demo_dialog.h"

#include <QDialogButtonBox>
#include <QFontDatabase>
#include <QLabel>
#include <QPlainTextEdit>
#include <QPushButton>
#include <QVBoxLayout>

namespace stun::ui {

DemoDialog::DemoDialog(const QString& out_dir, QWidget* parent)
    : QDialog(parent),
      log_(new QPlainTextEdit),
      buttons_(new QDialogButtonBox(QDialogButtonBox::Cancel)) {
  setObjectName("demo_dialog");
  setWindowTitle(tr("stun demo"));
  log_->setObjectName("demo_log");
  log_->setReadOnly(true);
  log_->setFont(QFontDatabase::systemFont(QFontDatabase::FixedFont));
  auto* layout = new QVBoxLayout(this);
  auto* what = new QLabel(tr("The demo pipeline into %1: a few minutes on two cores. Cancel "
                             "stops it; the next run resumes where it stopped.")
                              .arg(out_dir));
  what->setWordWrap(true);
  layout->addWidget(what);
  layout->addWidget(log_, 1);
  layout->addWidget(buttons_);
  connect(buttons_, &QDialogButtonBox::rejected, this, [this] {
    if (buttons_->button(QDialogButtonBox::Cancel)) {
      append(tr("cancelling: the training saves last.pt first"));
      emit cancel_requested();
    } else {
      close();
    }
  });
  resize(760, 480);
}

void DemoDialog::append(const QString& line) { log_->appendPlainText(line); }

QString DemoDialog::log() const { return log_->toPlainText(); }

void DemoDialog::set_ended() { buttons_->setStandardButtons(QDialogButtonBox::Close); }

}  // namespace stun::ui
