#pragma once
// The running job in the window's status bar: what it is doing, its
// progress and a Cancel button, over the window's one JobRunner. start() is
// the single way the window runs a job: exactly one of the handlers runs
// when that job ends, and nothing of it outlives it (no connection lingers
// to fire for the next job).

#include <QString>
#include <QWidget>

#include <functional>

#include "ui/job_runner.h"

QT_BEGIN_NAMESPACE
class QLabel;
class QProgressBar;
class QPushButton;
QT_END_NAMESPACE

namespace stun::ui {

struct JobHandlers {
  std::function<void()> finished;
  std::function<void(const QString& message)> failed;
  std::function<void()> cancelled;
};

class JobStatusBar : public QWidget {
  Q_OBJECT
 public:
  explicit JobStatusBar(JobRunner* runner, QWidget* parent = nullptr);

  // Starts `job` as `name`, showing `label` until its first progress report.
  // Returns false, starting nothing, when a job is running.
  bool start(const QString& name, const QString& label, JobRunner::Job job, JobHandlers handlers);
  bool busy() const;
  QString label() const;

 private:
  void on_progress(const QString& stage, double done, double total);
  void on_ended(const QString& name, JobRunner::Outcome outcome, const QString& message);

  JobRunner* runner_;
  QLabel* label_;
  QProgressBar* progress_;
  QPushButton* cancel_;
  QString name_;
  JobHandlers handlers_;
};

}  // namespace stun::ui
