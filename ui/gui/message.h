#pragma once
// Messages to the user go through one hook, so tests can read and dismiss
// them instead of blocking on a modal QMessageBox.

#include <QString>

#include <functional>

QT_BEGIN_NAMESPACE
class QWidget;
QT_END_NAMESPACE

namespace stun::ui {

enum class MessageKind { Information, Warning, Error };

using MessageHook = std::function<void(MessageKind, const QString& title, const QString& text)>;

// Replaces the default (a modal QMessageBox); an empty hook restores it.
void set_message_hook(MessageHook hook);

// Shows `text` through the hook, or in a message box over `parent`.
void show_message(QWidget* parent, MessageKind kind, const QString& title, const QString& text);

// A yes/no question ("Replace them?"). Answered by the question hook when one
// is set; else, while a message hook is set (tests, scripted runs, where
// nobody can answer), shown through it as a warning and answered no; else a
// modal box over `parent`.
using QuestionHook = std::function<bool(const QString& title, const QString& text)>;
void set_question_hook(QuestionHook hook);
bool ask_user(QWidget* parent, const QString& title, const QString& text);

}  // namespace stun::ui
