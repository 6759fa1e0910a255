#pragma once
// The QThread bridge to core jobs (docs/architecture.md "The job contract"):
// a job is a function of a JobContext; JobRunner runs it on a worker thread,
// turns its progress callback into signals and cancels it through an atomic
// flag. Core knows nothing of threads or Qt. Every job ends with exactly one
// ended() signal, whatever its outcome, so a receiver never waits for a signal
// that a failed or cancelled job does not send.

#include <QObject>
#include <QString>
#include <QThread>

#include <atomic>
#include <functional>
#include <memory>

#include "core/util/progress.h"

namespace stun::ui {

class JobRunner : public QObject {
  Q_OBJECT
 public:
  using Job = std::function<void(const JobContext&)>;
  enum class Outcome { Finished, Failed, Cancelled };
  Q_ENUM(Outcome)

  explicit JobRunner(QObject* parent = nullptr);
  ~JobRunner() override;

  // Starts `job` on a new worker thread. Returns false when a job is running.
  bool start(const QString& name, Job job);
  // Asks the running job to stop at its next check.
  void cancel();
  bool running() const;
  // Blocks until the worker thread has ended (for shutdown and tests).
  bool wait(int msecs = -1);

 Q_SIGNALS:
  void progress(const QString& stage, double done, double total);
  // The job `name` ended; `message` is the error's text when it failed.
  void ended(const QString& name, stun::ui::JobRunner::Outcome outcome, const QString& message);

 private:
  std::unique_ptr<QThread> thread_;
  std::shared_ptr<std::atomic<bool>> stop_;
};

}  // namespace stun::ui
