#include "ui/gui/message.h"

#include <QMessageBox>

#include "core/util/text.h"

namespace stun::ui {
namespace {

MessageHook& hook() {
  static MessageHook h;
  return h;
}

QuestionHook& question_hook() {
  static QuestionHook h;
  return h;
}

}  // namespace

void set_message_hook(MessageHook h) { hook() = std::move(h); }

void set_question_hook(QuestionHook h) { question_hook() = std::move(h); }

bool ask_user(QWidget* parent, const QString& title, const QString& raw) {
  const QString text = QString::fromStdString(shown(raw.toStdString(), Newlines::Keep));
  if (question_hook()) return question_hook()(title, text);
  if (hook()) {
    hook()(MessageKind::Warning, title, text);
    return false;
  }
  return QMessageBox::question(parent, title, text, QMessageBox::Yes | QMessageBox::No,
                               QMessageBox::No) == QMessageBox::Yes;
}

void show_message(QWidget* parent, MessageKind kind, const QString& title, const QString& raw) {
  // Messages name files and methods: their control characters are shown, not obeyed.
  const QString text = QString::fromStdString(shown(raw.toStdString(), Newlines::Keep));
  if (hook()) {
    hook()(kind, title, text);
    return;
  }
  switch (kind) {
    case MessageKind::Information:
      QMessageBox::information(parent, title, text);
      break;
    case MessageKind::Warning:
      QMessageBox::warning(parent, title, text);
      break;
    case MessageKind::Error:
      QMessageBox::critical(parent, title, text);
      break;
  }
}

}  // namespace stun::ui
