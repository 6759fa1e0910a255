#pragma once
// The QThread bridge to core jobs (architecture.md): a job is a function of a
// JobContext; JobRunner runs it on a worker thread, turns its progress
// callback into signals and cancels it through an atomic flag. Core knows
// nothing of threads or Qt.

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

  explicit JobRunner(QObject* parent = nullptr);
  ~JobRunner() override;

  // Starts `job` on a new worker thread. Returns false when a job is running.
  bool start(const QString& name, Job job);
  // Asks the running job to stop at its next check.
  void cancel();
  bool running() const;
  // Blocks until the worker thread has ended (for shutdown and tests).
  bool wait(int msecs = -1);

 signals:
  void progress(const QString& stage, double done, double total);
  void finished(const QString& name);
  void failed(const QString& name, const QString& message);
  void cancelled(const QString& name);

 private:
  std::unique_ptr<QThread> thread_;
  std::shared_ptr<std::atomic<bool>> stop_;
};

}  // namespace stun::ui
