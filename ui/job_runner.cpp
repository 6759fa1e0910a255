#include "ui/job_runner.h"

#include <exception>

#include "core/util/error.h"

namespace stun::ui {

JobRunner::JobRunner(QObject* parent) : QObject(parent) {}

JobRunner::~JobRunner() {
  cancel();
  wait();
}

bool JobRunner::running() const { return thread_ && thread_->isRunning(); }

bool JobRunner::start(const QString& name, Job job) {
  if (running()) return false;
  wait();
  stop_ = std::make_shared<std::atomic<bool>>(false);
  auto stop = stop_;
  // Signals are emitted from the worker thread; Qt queues them to receivers
  // living on the GUI thread.
  thread_.reset(QThread::create([this, name, stop, job = std::move(job)] {
    JobContext ctx;
    ctx.stop = [stop] { return stop->load(); };
    ctx.progress = [this](const Progress& p) {
      emit progress(QString::fromStdString(p.stage), p.done, p.total);
    };
    Outcome outcome = Outcome::Finished;
    QString message;
    try {
      job(ctx);
      if (stop->load()) outcome = Outcome::Cancelled;
    } catch (const Cancelled&) {
      outcome = Outcome::Cancelled;
    } catch (const std::exception& e) {
      outcome = Outcome::Failed;
      message = QString::fromUtf8(e.what());
    } catch (...) {
      outcome = Outcome::Failed;
      message = QStringLiteral("unknown error");
    }
    emit ended(name, outcome, message);
  }));
  thread_->start();
  return true;
}

void JobRunner::cancel() {
  if (stop_) stop_->store(true);
}

bool JobRunner::wait(int msecs) {
  if (!thread_) return true;
  return msecs < 0 ? thread_->wait() : thread_->wait(QDeadlineTimer(msecs));
}

}  // namespace stun::ui
