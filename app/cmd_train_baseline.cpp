// stun train-baseline: train a baseline of the paper's Table I (MC Dropout,
// PFE or BTL) with the data handling, presets, checkpoints and resume of
// train-teacher / train-student.

#include <cstdio>
#include <filesystem>
#include <iostream>

#include "app/args.h"
#include "app/commands.h"
#include "app/dataset_args.h"
#include "app/terminal.h"
#include "core/train/pfe.h"
#include "core/train/teacher.h"
#include "core/util/error.h"

namespace stun::cli {
namespace fs = std::filesystem;

int cmd_train_baseline(const Argv& argv) {
  Args a("train-baseline",
         "stun train-baseline --method mc-dropout|pfe|btl --data STRUCT_DIR --out DIR "
         "[--teacher CKPT] [--preset cpu] [--set FIELD=VALUE] [--resume]",
         "Trains a baseline of the paper's Table I (method.md \"Baselines\"):\n"
         "  mc-dropout  the teacher with dropout (p = 0.2) after every convolution, active in\n"
         "              training and at test time, triplet loss; `stun embed` runs 40 passes\n"
         "  pfe         frozen --teacher, only a variance head (Linear D -> D, softplus) trained\n"
         "              with -MLS on (query, positive) pairs; student_* preset fields apply\n"
         "  btl         L2-normalised mean + a 1-D variance (softplus), Bayesian triplet loss\n"
         "              (margin 0, KL weight 1e-6 to N(0, I/D)), the teacher's mining\n"
         "mc-dropout and btl start from --teacher's weights when given (as `stun experiment`\n"
         "does), else from random weights.\n"
         "Writes DIR/best.pt, DIR/last.pt (resumable), sidecars and DIR/curves.json.",
         {{"method", "NAME", "mc-dropout, pfe or btl"},
          {"data", "STRUCT_DIR",
           "folder with <name>_train.mat and <name>_val.mat (or a dataset folder)"},
          {"db-root", "DIR", "database image root (default: the dataset's database/ folder)"},
          {"q-root", "DIR", "query image root (default: the dataset's queries/ folder)"},
          {"out", "DIR", "output folder for checkpoints and curves"},
          {"teacher", "CKPT",
           "pfe: the trained teacher to freeze (required); mc-dropout, btl: the weights to "
           "start from"},
          {"dropout", "P", "mc-dropout: dropout probability (default 0.2)"},
          {"preset", "NAME", "paper, cpu (default) or tiny"},
          {"set", "FIELD=VALUE", "override a preset field, e.g. epochs=5", true},
          {"seed", "S", "random seed (default 1)"},
          {"max-steps", "N", "at most N batches per epoch (smoke runs; default: all)"},
          {"skip-bad-images", "",
           "train without missing or undecodable images (default: stop and list them)"},
          {"resume", "", "continue from DIR/last.pt"}});
  if (!a.parse(argv)) return 0;
  auto method = a.get("method"), data = a.get("data"), out = a.get("out");
  if (!method) throw StunError("stun train-baseline: --method mc-dropout|pfe|btl is required");
  if (!data) throw StunError("stun train-baseline: --data STRUCT_DIR is required");
  if (!out) throw StunError("stun train-baseline: --out DIR is required");
  if (*method != "mc-dropout" && *method != "pfe" && *method != "btl") {
    throw StunError("stun train-baseline: unknown --method '" + *method +
                    "' (expected mc-dropout, pfe or btl)");
  }
  TerminalProgress bar;
  const fs::path out_dir = *out;
  try {
    if (*method == "pfe") {
      auto teacher = a.get("teacher");
      if (!teacher) throw StunError("stun train-baseline --method pfe: --teacher CKPT is required");
      PfeTrainOptions o;
      set_training_options(o, *data, out_dir, a);
      o.teacher = *teacher;
      bool header = false;
      o.on_epoch = [&](const PfeEpoch& e) {
        bar.finish();
        if (!header) {
          std::printf("%5s %12s %12s %14s %10s %8s\n", "epoch", "loss", "val loss", "val sigma^2",
                      "lr", "seconds");
          header = true;
        }
        std::printf("%5d %12.4f %12.4f %14.4g %10.2e %8.1f\n", e.epoch + 1, e.loss, e.val_loss,
                    e.sigma_sq_mean, e.learning_rate, e.seconds);
        std::fflush(stdout);
      };
      const PfeTrainResult r = train_pfe(o, bar.context());
      bar.finish();
      print_skipped_images(r.bad_images, o.out_dir);
      std::printf("best: epoch %d -> %s\n", r.best_epoch + 1, r.best_checkpoint.string().c_str());
      return 0;
    }
    TeacherTrainOptions o;
    set_training_options(o, *data, out_dir, a);
    o.method = *method == "btl" ? "btl" : "mc_dropout";
    o.loss = "triplet";
    o.dropout_p = a.get_double("dropout", 0.2);
    o.pretrained = a.get_or("teacher", "");
    bool header = false;
    o.on_epoch = [&](const EpochRecord& e) {
      bar.finish();
      print_teacher_epoch(e, header);
    };
    const TeacherTrainResult r = train_teacher(o, bar.context());
    bar.finish();
    print_skipped_images(r.bad_images, o.out_dir);
    std::printf("best: epoch %d, validation recall@1 %.3f -> %s%s\n", r.best_epoch + 1,
                r.best_recall1, r.best_checkpoint.string().c_str(),
                r.stopped_early ? " (stopped early)" : "");
  } catch (const Cancelled&) {
    bar.finish();
    std::cerr << "stun train-baseline: interrupted; " << (out_dir / "last.pt").string()
              << " holds where training stopped: continue with --resume\n";
    throw;
  }
  return 0;
}

}  // namespace stun::cli
