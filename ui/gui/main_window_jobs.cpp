// MainWindow's jobs: opening, embedding, training and the demo pipeline,
// each started through start_job() (the one JobStatusBar path, so exactly
// one handler runs when the job ends), and the export of every figure.

#include <QApplication>
#include <QDir>
#include <QFileDialog>
#include <QFileInfo>
#include <QStackedWidget>
#include <QStatusBar>
#include <QTabWidget>
#include <QTimer>

#include <cstdio>
#include <memory>
#include <optional>

#include "core/io/msls.h"
#include "core/jobs/stun_pickle.h"
#include "core/torchio/numpy_pickle.h"
#include "core/util/error.h"
#include "core/util/output_set.h"
#include "core/util/text.h"
#include "ui/charts/export.h"
#include "ui/charts/gallery.h"
#include "ui/charts/style.h"
#include "ui/gui/demo_dialog.h"
#include "ui/gui/job_dialogs.h"
#include "ui/gui/job_status_bar.h"
#include "ui/gui/main_window.h"

#include "core/jobs/train_job.h"
#include "ui/gui/message.h"
#include "ui/gui/recent_files.h"
#include "ui/gui/session.h"
#include "ui/gui/view_state.h"
#include "ui/report/report_writer.h"

namespace stun::ui {
namespace {

const char* const kLoadJob = "load";
const char* const kEmbedJob = "embed";
const char* const kTrainJob = "training";
const char* const kDemoJob = "demo";
const char* const kVerifyJob = "verification";

}  // namespace

bool MainWindow::start_job(const QString& name, const QString& label, JobRunner::Job job,
                           JobHandlers handlers) {
  if (status_->busy()) {
    show_message(
        this, MessageKind::Information, tr("Busy"),
        tr("Another job is running (%1); cancel it or wait for it to end.").arg(status_->label()));
    return false;
  }
  if (!handlers.cancelled) {
    handlers.cancelled = [this, name] {
      statusBar()->showMessage(tr("%1 cancelled").arg(name), 5000);
    };
  }
  return status_->start(name, label, std::move(job), std::move(handlers));
}

void MainWindow::choose_file() {
  const QStringList recent = recent_files();
  const QString start = recent.isEmpty() ? QDir::homePath() : QFileInfo(recent.front()).path();
  const QString f = QFileDialog::getOpenFileName(
      this, tr("Open run file"), start,
      tr("Run files and STUN result pickles (*.h5 *.pickle *.pkl);;All files (*)"));
  if (!f.isEmpty()) open_file(f);
}

bool MainWindow::open_file(const QString& path) {
  if (is_msls_folder(path.toStdString())) {
    // An MSLS folder is a dataset, not a run: embed it (with checkpoints).
    choose_embedding_of(path);
    return false;
  }
  if (looks_like_pickle(path.toStdString())) {
    // The released STUN evaluation's result pickle needs its split's
    // structure file.
    const QString mat = QFileDialog::getOpenFileName(
        this, tr("Structure file of %1").arg(QFileInfo(path).fileName()), QFileInfo(path).path(),
        tr("NetVLAD structure files (*.mat);;All files (*)"));
    if (mat.isEmpty()) {
      statusBar()->showMessage(
          tr("opening %1 cancelled: it needs its structure file").arg(QFileInfo(path).fileName()),
          8000);
      return false;
    }
    return open_stun_pickle(path, mat);
  }
  auto result = std::make_shared<std::unique_ptr<Session>>();
  const std::filesystem::path p = path.toStdString();
  JobHandlers h;
  h.finished = [this, result, path] {
    if (!*result) return;
    recent_->add(path);
    show_session(std::move(*result));
  };
  h.failed = [this, path](const QString& message) {
    show_message(this, MessageKind::Error, tr("Cannot open run file"),
                 tr("%1\n\n%2\n\nThe window stays as it was.").arg(path, message));
    emit load_failed(message);
  };
  h.cancelled = [this] {
    statusBar()->showMessage(tr("opening cancelled"), 5000);
    emit load_failed(tr("cancelled"));
  };
  return start_job(
      kLoadJob, tr("opening %1").arg(QFileInfo(path).fileName()),
      [result, p, derived = derived_options_](const JobContext& ctx) {
        *result = load_session(p, ctx, derived);
      },
      std::move(h));
}

bool MainWindow::open_stun_pickle(const QString& pickle, const QString& structure) {
  auto result = std::make_shared<std::unique_ptr<Session>>();
  const std::filesystem::path p = pickle.toStdString(), mat = structure.toStdString();
  JobHandlers h;
  h.finished = [this, result] {
    if (!*result) return;
    const std::vector<std::string> notes = (*result)->import_notes;
    show_session(std::move(*result));
    if (!notes.empty()) statusBar()->showMessage(shown_text(notes.front()), 10000);
  };
  h.failed = [this, pickle](const QString& message) {
    show_message(this, MessageKind::Error, tr("Cannot open the STUN result pickle"),
                 tr("%1\n\n%2\n\nThe window stays as it was.").arg(pickle, message));
    emit load_failed(message);
  };
  h.cancelled = [this] {
    statusBar()->showMessage(tr("opening cancelled"), 5000);
    emit load_failed(tr("cancelled"));
  };
  return start_job(
      kLoadJob, tr("importing %1").arg(QFileInfo(pickle).fileName()),
      [result, p, mat, derived = derived_options_](const JobContext& ctx) {
        StunPickleImport im;
        RunFile run = import_stun_pickle(p, mat, {}, {}, im, ctx);
        *result = make_session(std::move(run), p, ctx, derived);
        (*result)->import_notes = im.notes;
      },
      std::move(h));
}

void MainWindow::choose_export_matches() {
  if (!session_ || method_ < 0) {
    show_message(this, MessageKind::Information, tr("Nothing to export"),
                 tr("Open a run file first."));
    return;
  }
  const QString dir =
      QFileDialog::getExistingDirectory(this, tr("Export the selected queries' matches into"));
  if (dir.isEmpty()) return;
  const QStringList files = export_selected_matches(dir);
  statusBar()->showMessage(tr("%1 images written to %2").arg(files.size()).arg(dir), 8000);
}

QStringList MainWindow::export_selected_matches(const QString& dir) {
  QStringList files;
  if (!session_ || method_ < 0) return files;
  std::vector<int64_t> queries = selected_queries();
  if (queries.empty() && current_query() >= 0) queries.push_back(current_query());
  if (!QDir().mkpath(dir)) {
    show_message(this, MessageKind::Error, tr("Cannot export"),
                 tr("%1: cannot create the folder").arg(dir));
    return files;
  }
  const MethodData& m = session_->methods[size_t(method_)];
  try {
    for (int64_t q : queries) {
      auto fig = make_matches_figure(m, session_->run, q, state_->k());
      const QString f = dir + QString::asprintf("/q%06lld.png", (long long)q);
      export_png(*fig, f.toStdString(), 150.0);
      files << f;
    }
  } catch (const StunError& e) {
    show_message(this, MessageKind::Error, tr("Cannot export"), QString::fromStdString(e.what()));
  }
  return files;
}

void MainWindow::choose_export_all() {
  if (!session_) {
    show_message(this, MessageKind::Information, tr("Nothing to export"),
                 tr("Open a run file first."));
    return;
  }
  const QString dir = QFileDialog::getExistingDirectory(this, tr("Export all figures into"));
  if (!dir.isEmpty()) export_all(dir);
}

void MainWindow::export_all(const QString& dir) {
  if (!session_) return;
  ReportOptions opt;
  opt.out = dir.toStdString();
  opt.metric = metric_;
  opt.eval.eval.num_edges = state_->num_bins() + 1;
  opt.eval.eval.binning = state_->binning();
  opt.source = session_->path.string();
  QApplication::setOverrideCursor(Qt::WaitCursor);
  try {
    std::optional<ReportSummary> written;
    try {
      written = write_report(session_->run, opt);
    } catch (const OutputConflict& e) {
      // Refused before anything was written: the folder holds other output.
      QApplication::restoreOverrideCursor();
      if (!ask_user(this, tr("Replace the folder's files?"),
                    QString::fromStdString(e.what()) + tr("\n\nReplace them with this report?")))
        return;
      opt.force = true;
      QApplication::setOverrideCursor(Qt::WaitCursor);
      written = write_report(session_->run, opt);
    }
    const ReportSummary& s = *written;
    QApplication::restoreOverrideCursor();
    statusBar()->showMessage(tr("wrote %1 figures and Table I into %2").arg(s.num_figures).arg(dir),
                             8000);
  } catch (const std::exception& e) {
    QApplication::restoreOverrideCursor();
    show_message(this, MessageKind::Error, tr("Export failed"), QString::fromUtf8(e.what()));
  }
}

void MainWindow::choose_embedding() {
  const QString structure =
      QFileDialog::getOpenFileName(this, tr("Dataset split: structure file"), QDir::homePath(),
                                   tr("Structure files (*.mat);;All files (*)"));
  if (structure.isEmpty()) return;
  choose_embedding_of(structure);
}

void MainWindow::choose_msls_embedding() {
  const QString dir = QFileDialog::getExistingDirectory(
      this, tr("MSLS folder (the root holding train_val/, or one city)"), QDir::homePath());
  if (dir.isEmpty()) return;
  if (!is_msls_folder(dir.toStdString())) {
    show_message(this, MessageKind::Error, tr("Not an MSLS folder"),
                 tr("%1\n\nexpected train_val/<city>/{database,query}/ with postprocessed.csv, "
                    "or one city's folder holding database/ and query/.")
                     .arg(dir));
    return;
  }
  choose_embedding_of(dir);
}

void MainWindow::choose_embedding_of(const QString& structure) {
  const QStringList checkpoints = QFileDialog::getOpenFileNames(
      this, tr("Checkpoints to embed with"), QFileInfo(structure).path(),
      tr("Checkpoints (*.pt *.pth *.ckpt);;All files (*)"));
  if (checkpoints.isEmpty()) return;
  EmbedRequest request;
  request.structure = structure.toStdString();
  for (const QString& c : checkpoints) request.checkpoints.emplace_back(c.toStdString());
  if (!choose_embedding_options(request)) return;
  const QString out =
      QFileDialog::getSaveFileName(this, tr("Write the run file"),
                                   QFileInfo(structure).path() + "/run.h5", tr("Run files (*.h5)"));
  if (out.isEmpty()) return;
  request.out = out.toStdString();
  embed(request);
}

bool MainWindow::choose_embedding_options(EmbedRequest& request) {
  EmbedOptionsDialog dialog(request, this);
  if (dialog.exec() != QDialog::Accepted) return false;
  request = dialog.request();
  return true;
}

bool MainWindow::embed(const EmbedRequest& request) {
  const QString out = QString::fromStdString(request.out.string());
  JobHandlers h;
  h.finished = [this, out] { open_file(out); };
  h.failed = [this](const QString& message) {
    show_message(this, MessageKind::Error, tr("Embedding failed"), message);
  };
  return start_job(
      kEmbedJob, tr("embedding"),
      [request](const JobContext& ctx) { embed_to_run_file(request, ctx); }, std::move(h));
}

void MainWindow::choose_training() {
  TrainDialog dialog(this, session_ != nullptr);
  if (dialog.exec() != QDialog::Accepted) return;
  const TrainRequest request = dialog.request();
  if (request.data.empty()) {
    show_message(this, MessageKind::Information, tr("No dataset"),
                 tr("Choose the dataset folder to train on."));
    return;
  }
  train(request, dialog.add_to_run());
}

bool MainWindow::train(const TrainRequest& request, bool add_to_run) {
  const QString out = QString::fromStdString(request.out_dir.string());
  auto best = std::make_shared<std::filesystem::path>();
  JobHandlers h;
  h.finished = [this, out, best, add_to_run] {
    statusBar()->showMessage(tr("training finished: checkpoints in %1").arg(out), 10000);
    emit training_finished(out);
    // The next job once this one has left the status bar.
    if (add_to_run && session_ && !best->empty()) {
      const std::filesystem::path checkpoint = *best;
      QTimer::singleShot(0, this, [this, checkpoint] { add_to_open_run({checkpoint}); });
    }
  };
  h.failed = [this](const QString& message) {
    show_message(this, MessageKind::Error, tr("Training failed"), message);
  };
  auto job = [this, request, best](const JobContext& ctx) {
    TrainEvents events;
    events.curves = [this](const TrainingCurves& curves) {
      // Worker thread: hand a copy of the curves to the window.
      QMetaObject::invokeMethod(
          this, [this, curves] { show_live_curves(curves); }, Qt::QueuedConnection);
    };
    *best = train_job(request, events, ctx).best_checkpoint;
  };
  if (!start_job(kTrainJob, tr("training"), std::move(job), std::move(h))) return false;
  emit state_->training_curves(TrainingCurves{});  // none yet
  stack_->setCurrentIndex(1);
  show_view("training");
  return true;
}

bool MainWindow::add_to_open_run(const std::vector<std::filesystem::path>& checkpoints) {
  if (!session_) return false;
  const std::filesystem::path path = session_->path;
  auto names = std::make_shared<std::vector<std::string>>();
  JobHandlers h;
  h.finished = [this, path, names] {
    QStringList added;
    for (const auto& n : *names) added << shown_text(n);
    statusBar()->showMessage(
        tr("added %1 to %2").arg(added.join(", "), QString::fromStdString(path.string())), 10000);
    emit result_added(added);
    const QString file = QString::fromStdString(path.string());
    QTimer::singleShot(0, this, [this, file] { open_file(file); });
  };
  h.failed = [this](const QString& message) {
    show_message(this, MessageKind::Error, tr("Adding to the run failed"), message);
  };
  auto job = [path, checkpoints, names](const JobContext& ctx) {
    *names = add_to_run_file(path, checkpoints, 40, ctx);
  };
  return start_job(kEmbedJob, tr("adding to the run"), std::move(job), std::move(h));
}

void MainWindow::choose_verification() {
  if (!session_) return;
  std::vector<std::pair<std::string, int64_t>> methods;
  for (const MethodRecord& m : session_->run.methods)
    if (!m.is_derived()) methods.emplace_back(m.name, m.retrieval.k());
  VerifyDialog dialog(methods, this);
  if (dialog.exec() != QDialog::Accepted) return;
  verify_open_run(dialog.request());
}

bool MainWindow::verify_open_run(const VerifyRequest& request) {
  if (!session_) return false;
  const std::filesystem::path path = session_->path;
  auto result = std::make_shared<VerifyResult>();
  JobHandlers h;
  h.finished = [this, path, result] {
    QString text = tr("verified %1's top-%2 in %3 s (%4 of %5 images from the cache)")
                       .arg(shown_text(result->record.method))
                       .arg(result->record.inliers.cols)
                       .arg(result->feature_seconds + result->pair_seconds, 0, 'f', 1)
                       .arg(result->images_cached)
                       .arg(result->images);
    statusBar()->showMessage(text, 10000);
    if (!result->notes.empty()) {
      QStringList notes;
      for (const auto& n : result->notes) notes << QString::fromStdString(shown(n, Newlines::Keep));
      show_message(this, MessageKind::Warning, tr("Verification"), notes.join("\n\n"));
    }
    const QString file = QString::fromStdString(path.string());
    QTimer::singleShot(0, this, [this, file] { open_file(file); });
  };
  h.failed = [this](const QString& message) {
    show_message(this, MessageKind::Error, tr("Verification failed"), message);
  };
  VerifyOptions options;
  try {
    options = request.options();
  } catch (const StunError& e) {
    show_message(this, MessageKind::Error, tr("Verification"), QString::fromStdString(e.what()));
    return false;
  }
  auto job = [path, options, result](const JobContext& ctx) {
    *result = verify_run_file(path, options, ctx);
  };
  return start_job(kVerifyJob, tr("verifying %1").arg(shown_text(request.method)), std::move(job),
                   std::move(h));
}

void MainWindow::show_live_curves(const TrainingCurves& curves) {
  emit state_->training_curves(curves);
  emit training_epoch(int(curves.series.front().second.size()));
}

DemoDialog* MainWindow::demo_dialog() const { return demo_dialog_.data(); }

bool MainWindow::run_demo() {
  if (status_->busy()) {
    show_message(
        this, MessageKind::Information, tr("Busy"),
        tr("Another job is running (%1); cancel it or wait for it to end.").arg(status_->label()));
    return false;
  }
  const DemoOptions options = demo_options_;
  auto* dialog = new DemoDialog(QString::fromStdString(options.out.string()), this);
  dialog->setAttribute(Qt::WA_DeleteOnClose);
  demo_dialog_ = dialog;
  connect(dialog, &DemoDialog::cancel_requested, jobs_, &JobRunner::cancel);
  // The pipeline reports on the worker thread; its lines reach the dialog
  // through the window's event loop.
  QPointer<DemoDialog> log = dialog;
  auto say = [this, log](const std::string& line) {
    QMetaObject::invokeMethod(
        this,
        [log, text = QString::fromStdString(line)] {
          if (log) log->append(text);
        },
        Qt::QueuedConnection);
  };
  DemoEvents events;
  events.stage = [say](int n, int total, const std::string& what) {
    say("[" + std::to_string(n) + "/" + std::to_string(total) + "] " + what);
  };
  events.note = say;
  events.teacher_epoch = [say](const EpochRecord& e) {
    char line[160];
    std::snprintf(line, sizeof line, "  epoch %2d: loss %.4f, validation recall@1 %.3f, %.0f s",
                  e.epoch + 1, e.loss, e.val_recall1, e.seconds);
    say(line);
  };
  events.student_epoch = [say](const StudentEpoch& e) {
    char line[160];
    std::snprintf(line, sizeof line,
                  "  epoch %2d: loss %.4f, validation recall@1 %.3f, ECE_r@1 %.3f, %.0f s",
                  e.epoch + 1, e.loss, e.val_recall1, e.val_ece_r1, e.seconds);
    say(line);
  };
  auto run_path = std::make_shared<std::filesystem::path>();
  JobHandlers h;
  h.finished = [this, log, run_path] {
    if (log) log->close();
    open_file(QString::fromStdString(run_path->string()));
  };
  h.failed = [this, log](const QString& message) {
    if (log) {
      log->append(tr("\nthe demo failed: %1").arg(message));
      log->set_ended();
    }
    show_message(this, MessageKind::Error, tr("The demo failed"), message);
  };
  h.cancelled = [this, log] {
    if (log) {
      log->append(tr("\ncancelled; run the demo again to resume"));
      log->set_ended();
    }
    statusBar()->showMessage(tr("demo cancelled"), 5000);
  };
  auto job = [options, events, run_path](const JobContext& ctx) {
    *run_path = ::stun::run_demo(options, events, ctx).run_path;
  };
  if (!start_job(kDemoJob, tr("demo"), std::move(job), std::move(h))) {
    dialog->close();
    return false;
  }
  dialog->show();
  return true;
}

}  // namespace stun::ui
