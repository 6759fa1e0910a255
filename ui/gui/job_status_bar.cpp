#include "ui/gui/job_status_bar.h"

#include <QHBoxLayout>
#include <QLabel>
#include <QProgressBar>
#include <QPushButton>

#include <algorithm>

namespace stun::ui {

JobStatusBar::JobStatusBar(JobRunner* runner, QWidget* parent)
    : QWidget(parent),
      runner_(runner),
      label_(new QLabel),
      progress_(new QProgressBar),
      cancel_(new QPushButton(tr("Cancel"))) {
  setObjectName("job_status");
  progress_->setMaximumWidth(260);
  progress_->setTextVisible(true);
  cancel_->setObjectName("job_cancel");
  auto* layout = new QHBoxLayout(this);
  layout->setContentsMargins(0, 0, 0, 0);
  layout->addWidget(label_);
  layout->addWidget(progress_);
  layout->addWidget(cancel_);
  hide();
  connect(cancel_, &QPushButton::clicked, runner_, &JobRunner::cancel);
  connect(runner_, &JobRunner::progress, this, &JobStatusBar::on_progress);
  connect(runner_, &JobRunner::ended, this, &JobStatusBar::on_ended);
}

bool JobStatusBar::busy() const { return runner_->running() || !name_.isEmpty(); }

QString JobStatusBar::label() const { return label_->text(); }

bool JobStatusBar::start(const QString& name, const QString& label, JobRunner::Job job,
                         JobHandlers handlers) {
  if (busy()) return false;
  name_ = name;
  handlers_ = std::move(handlers);
  label_->setText(label);
  progress_->setRange(0, 0);
  show();
  if (!runner_->start(name, std::move(job))) {
    name_.clear();
    handlers_ = {};
    hide();
    return false;
  }
  return true;
}

void JobStatusBar::on_progress(const QString& stage, double done, double total) {
  label_->setText(stage);
  if (total > 0) {
    progress_->setRange(0, 1000);
    progress_->setValue(int(1000.0 * std::clamp(done / total, 0.0, 1.0)));
  } else {
    progress_->setRange(0, 0);
  }
}

void JobStatusBar::on_ended(const QString& name, JobRunner::Outcome outcome,
                            const QString& message) {
  if (name != name_) return;
  // The worker's last signal is here and its thread is ending: wait for it,
  // so that a handler can start the next job (opening the run just embedded).
  runner_->wait();
  hide();
  const JobHandlers h = std::move(handlers_);
  handlers_ = {};
  name_.clear();
  switch (outcome) {
    case JobRunner::Outcome::Finished:
      if (h.finished) h.finished();
      break;
    case JobRunner::Outcome::Failed:
      if (h.failed) h.failed(message);
      break;
    case JobRunner::Outcome::Cancelled:
      if (h.cancelled) h.cancelled();
      break;
  }
}

}  // namespace stun::ui
