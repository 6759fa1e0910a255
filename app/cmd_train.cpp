// stun train-teacher, train-student, train-baseline: the training job of
// core/jobs/train_job.h, the one the GUI's Train dialog runs, with the
// options TrainRequest describes, an epoch table and resume after Ctrl-C.

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

#include "app/commands.h"
#include "app/dataset_args.h"
#include "app/launcher.h"
#include "app/terminal.h"
#include "core/dist/dist_config.h"
#include "core/jobs/train_job.h"
#include "core/util/error.h"

namespace stun::cli {
namespace fs = std::filesystem;

namespace {

void print_student_epoch(const StudentEpoch& e, bool& header) {
  if (!header) {
    std::printf("%5s %10s %14s %10s %12s %8s %8s\n", "epoch", "loss", "val recall@1", "val ECE",
                "sigma^2 mean", "spread", "seconds");
    header = true;
  }
  std::printf("%5d %10.5f %14.3f %10.3f %12.6g %8.2g %8.1f\n", e.epoch + 1, e.loss, e.val_recall1,
              e.val_ece_r1, e.sigma_sq_mean, e.spread, e.seconds);
  std::fflush(stdout);
}

void print_pfe_epoch(const PfeEpoch& e, bool& header) {
  if (!header) {
    std::printf("%5s %12s %12s %14s %10s %8s\n", "epoch", "loss", "val loss", "val sigma^2", "lr",
                "seconds");
    header = true;
  }
  std::printf("%5d %12.4f %12.4f %14.4g %10.2e %8.1f\n", e.epoch + 1, e.loss, e.val_loss,
              e.sigma_sq_mean, e.learning_rate, e.seconds);
  std::fflush(stdout);
}

// Trains `request` with a progress bar and a table of epochs; prints the
// kept epoch. On Ctrl-C, says where training stopped and how to continue.
int run_training(const std::string& command, const TrainRequest& request) {
  // In a data-parallel job rank 0 speaks for all: the others train quietly.
  const auto job = resolve_dist_config(request.dist, process_environment(), false);
  if (job && job->rank != 0) {
    train_job(request, {}, quiet_context());
    return 0;
  }
  TerminalProgress bar;
  bool header = false;
  TrainEvents events;
  events.teacher_epoch = [&](const EpochRecord& e) {
    bar.finish();
    print_teacher_epoch(e, header);
  };
  events.student_epoch = [&](const StudentEpoch& e) {
    bar.finish();
    print_student_epoch(e, header);
  };
  events.pfe_epoch = [&](const PfeEpoch& e) {
    bar.finish();
    print_pfe_epoch(e, header);
  };
  TrainOutcome r;
  try {
    r = train_job(request, events, bar.context());
  } catch (const Cancelled&) {
    bar.finish();
    std::cerr << "stun " << command << ": interrupted; " << (request.out_dir / "last.pt").string()
              << " holds where training stopped: continue with --resume\n";
    throw;
  }
  bar.finish();
  print_skipped_images(r.bad_images, request.out_dir);
  const std::string method = request.method;
  if (method == "student") {
    if (!header)
      for (const auto& e : r.student.epochs) print_student_epoch(e, header);  // resumed at the end
    std::printf("started from %s\n", r.student.init.c_str());
    std::printf("best: epoch %d -> %s\n", r.student.best_epoch + 1,
                r.best_checkpoint.string().c_str());
    if (!r.student.warning.empty()) std::printf("warning: %s\n", r.student.warning.c_str());
  } else if (method == "pfe") {
    if (!header)
      for (const auto& e : r.pfe.epochs) print_pfe_epoch(e, header);
    std::printf("best: epoch %d -> %s\n", r.pfe.best_epoch + 1, r.best_checkpoint.string().c_str());
  } else {
    if (!header)
      for (const auto& e : r.teacher.epochs) print_teacher_epoch(e, header);
    std::printf("best: epoch %d, validation recall@1 %.3f -> %s%s\n", r.teacher.best_epoch + 1,
                r.teacher.best_recall1, r.best_checkpoint.string().c_str(),
                r.teacher.stopped_early ? " (stopped early)" : "");
  }
  return 0;
}

// A training command: its options are TrainRequest's (describe_train_request).
Run define_training(CLI::App& cmd, const std::string& method) {
  auto request = std::make_shared<TrainRequest>();
  request->method = method;
  CliOptions options(cmd);
  describe_train_request(cmd.get_name(), *request, options);
  show_dist_defaults(cmd);
  request->distributed = true;
  return [request, name = cmd.get_name()] {
    if (request->method == "pfe" && request->teacher.empty())
      throw StunError("stun " + name + " --method pfe: --teacher CKPT is required");
    // Checked before any rank starts: a bad job is one message, not N.
    resolve_dist_config(request->dist, process_environment(), false);
    if (request->dist.nproc > 0) return launch_local_ranks(request->dist.nproc, 10.0);
    return run_training(name, *request);
  };
}

}  // namespace

Run define_train_teacher(CLI::App& cmd) {
  describe(cmd,
           "Trains a teacher (backbone + GeM + L2 head) with a contrastive, triplet or quadruplet\n"
           "loss and the NetVLAD-style mining of the released code: per epoch the embedding cache\n"
           "is refreshed, tuples mined (1000 random + remembered negatives, 10 violating ones per\n"
           "tuple), Adam with weight decay steps over batches, the learning rate decays, and\n"
           "validation recall@1 is measured. Writes DIR/best.pt, DIR/last.pt (resumable after\n"
           "Ctrl-C), their JSON sidecars and DIR/curves.json.");
  return define_training(cmd, "teacher");
}

Run define_train_student(CLI::App& cmd) {
  describe(cmd,
           "Trains the STUN student over every training image (database and queries): the frozen\n"
           "teacher supplies mu_T, the student (teacher's backbone and mean head plus a variance\n"
           "head) starts where the teacher started, as the released code does, and learns to\n"
           "reproduce it and its own uncertainty. Validation recall@1, ECE_r@1 and the\n"
           "uncertainty's spread every epoch; DIR/best.pt is the epoch with the lowest validation\n"
           "ECE among those within --recall-tolerance of the best validation recall@1 (or the\n"
           "highest recall@1 with --select recall). A kept student whose uncertainty is nearly\n"
           "constant is reported. DIR/last.pt is resumable.");
  return define_training(cmd, "student");
}

Run define_train_baseline(CLI::App& cmd) {
  describe(
      cmd,
      "Trains a baseline of the paper's Table I:\n"
      "  mc-dropout  the teacher with dropout (p = 0.2) after every convolution, active in\n"
      "              training and at test time, triplet loss; `stun embed` runs 40 passes\n"
      "  pfe         frozen --teacher, only a variance head (Linear D -> D, softplus) trained\n"
      "              with -MLS on (query, positive) pairs; student_* preset fields apply\n"
      "  btl         L2-normalised mean + a 1-D variance (softplus), Bayesian triplet loss\n"
      "              (margin 0, KL weight 1e-6 to N(0, I/D)), the teacher's mining\n"
      "mc-dropout and btl start from --teacher's weights when given (as `stun experiment`\n"
      "does), else from random weights.\n"
      "Writes DIR/best.pt, DIR/last.pt (resumable), sidecars and DIR/curves.json.");
  return define_training(cmd, "");
}

}  // namespace stun::cli
