// JobRunner runs a real core job off the GUI thread, reports progress as
// signals, surfaces errors as messages and cancels through the stop check;
// every job, whatever its outcome, ends with exactly one ended() signal.

#include <QSignalSpy>
#include <QtTest>

#include "core/eval/random_benchmark.h"
#include "core/jobs/evaluate_run.h"
#include "core/util/error.h"
#include "ui/job_runner.h"

using namespace stun;

class JobRunnerTest : public QObject {
  Q_OBJECT
 private slots:
  void runsEvaluationOffThread() {
    ui::JobRunner runner;
    QSignalSpy progress(&runner, &ui::JobRunner::progress);
    QSignalSpy done(&runner, &ui::JobRunner::ended);
    double recall1 = -1.0;
    Qt::HANDLE job_thread = nullptr;
    QVERIFY(runner.start("eval", [&](const JobContext& ctx) {
      job_thread = QThread::currentThreadId();
      RandomBenchmarkSpec spec;
      spec.num_db = 300;
      spec.num_queries = 200;
      spec.dim = 16;
      RandomBenchmark b = make_random_benchmark(spec);
      PlaceDataset d;
      d.utm_db = b.utm_db;
      d.utm_q = b.utm_q;
      d.db_images.assign(300, "");
      d.q_images.assign(200, "");
      std::vector<MethodDescriptors> m(1);
      m[0].name = "m";
      m[0].db_mu = b.db_mu;
      m[0].q_mu = b.q_mu;
      m[0].q_sigma_sq = b.q_sigma_sq;
      RunFile run = build_run(d, std::move(m), 10.0, 10, ctx);
      recall1 = evaluate_run(run, {}, ctx).methods.front().second.recall.at(1);
    }));
    QTRY_COMPARE_WITH_TIMEOUT(done.count(), 1, 30000);
    QCOMPARE(done.first().first().toString(), QString("eval"));
    QCOMPARE(done.first().at(1).value<ui::JobRunner::Outcome>(), ui::JobRunner::Outcome::Finished);
    QVERIFY(job_thread != QThread::currentThreadId());
    QVERIFY(recall1 >= 0.0 && recall1 <= 1.0);
    QVERIFY(progress.count() > 0);
    QStringList stages;
    for (const auto& call : progress) stages << call.first().toString();
    QVERIFY(stages.contains("kNN"));
    QVERIFY(stages.contains("positives"));
  }

  void reportsErrorsAsMessages() {
    ui::JobRunner runner;
    QSignalSpy ended(&runner, &ui::JobRunner::ended);
    runner.start("bad",
                 [](const JobContext&) { throw StunError("x.h5: /methods/a/q_mu is missing"); });
    QTRY_COMPARE_WITH_TIMEOUT(ended.count(), 1, 5000);
    QCOMPARE(ended.first().at(1).value<ui::JobRunner::Outcome>(), ui::JobRunner::Outcome::Failed);
    QCOMPARE(ended.first().at(2).toString(), QString("x.h5: /methods/a/q_mu is missing"));
    // The next job runs after a failed one, and ends once.
    QVERIFY(runner.wait(5000));
    QVERIFY(runner.start("good", [](const JobContext&) {}));
    QTRY_COMPARE_WITH_TIMEOUT(ended.count(), 2, 5000);
    QCOMPARE(ended.at(1).at(0).toString(), QString("good"));
    QCOMPARE(ended.at(1).at(1).value<ui::JobRunner::Outcome>(), ui::JobRunner::Outcome::Finished);
  }

  void cancelStopsTheJob() {
    ui::JobRunner runner;
    QSignalSpy cancelled(&runner, &ui::JobRunner::ended);
    std::atomic<bool> started{false};
    runner.start("loop", [&](const JobContext& ctx) {
      started = true;
      for (;;) {
        ctx.check_stop();
        QThread::msleep(1);
      }
    });
    QTRY_VERIFY_WITH_TIMEOUT(started.load(), 5000);
    runner.cancel();
    QTRY_COMPARE_WITH_TIMEOUT(cancelled.count(), 1, 5000);
    QCOMPARE(cancelled.first().at(1).value<ui::JobRunner::Outcome>(),
             ui::JobRunner::Outcome::Cancelled);
    QVERIFY(runner.wait(5000));
    QVERIFY(!runner.running());
  }
};

QTEST_GUILESS_MAIN(JobRunnerTest)
#include "job_runner_test.moc"
