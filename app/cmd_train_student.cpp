// stun train-student: train the STUN student from a frozen teacher.

#include <cstdio>
#include <filesystem>
#include <iostream>

#include "app/args.h"
#include "app/commands.h"
#include "app/dataset_args.h"
#include "app/terminal.h"
#include "core/train/student.h"
#include "core/util/error.h"

namespace stun::cli {
namespace fs = std::filesystem;

int cmd_train_student(const Argv& argv) {
  Args a(
      "train-student",
      "stun train-student --data STRUCT_DIR --teacher CKPT --out DIR [--preset cpu] [--loss "
      "reference] [--init initial|trained-teacher]",
      "Trains the STUN student over every training image (database and queries): the frozen\n"
      "teacher supplies mu_T, the student (teacher's backbone and mean head plus a variance head)\n"
      "starts where the teacher started, as the released code does, and learns to reproduce it\n"
      "and its own uncertainty. Validation recall@1, ECE_r@1 and the uncertainty's spread every\n"
      "epoch; DIR/best.pt is the epoch with the lowest validation ECE among those within 0.01 of\n"
      "the best validation recall@1 (or the highest recall@1 with --select recall). A kept\n"
      "student whose uncertainty is nearly constant is reported. DIR/last.pt is resumable.",
      {{"data", "STRUCT_DIR",
        "folder with <name>_train.mat and <name>_val.mat (or a dataset folder)"},
       {"db-root", "DIR", "database image root (default: the dataset's database/ folder)"},
       {"q-root", "DIR", "query image root (default: the dataset's queries/ folder)"},
       {"teacher", "CKPT", "the trained teacher (this project's checkpoint or a torch.save file)"},
       {"out", "DIR", "output folder for checkpoints and curves"},
       {"loss", "FORM",
        "reference (released code, default) or gaussian-nll (the paper's equation)"},
       {"select", "BY", "ece (default) or recall"},
       {"preset", "NAME", "paper, cpu (default) or tiny"},
       {"set", "FIELD=VALUE", "override a preset field, e.g. student_epochs=5", true},
       {"init", "FROM",
        "initial (default: the teacher's initial weights, ImageNet or its seeded random "
        "initialisation) or trained-teacher (the trained teacher's weights)"},
       {"variance-init", "HOW",
        "inside-clamp (default: the head starts where the released loss trains it) or pytorch "
        "(PyTorch's default, as the released code: the head gets no gradient)"},
       {"pretrained", "FILE",
        "ImageNet weights the teacher started from (default: as its sidecar records)"},
       {"recall-tolerance", "T",
        "--select ece: choose among epochs within T of the best recall@1 (default 0.01)"},
       {"seed", "S", "random seed (default 1)"},
       {"skip-bad-images", "",
        "train without missing or undecodable images (default: stop and list them)"},
       {"resume", "", "continue from DIR/last.pt (also after Ctrl-C mid-epoch)"}});
  if (!a.parse(argv)) return 0;
  auto data = a.get("data"), out = a.get("out"), teacher = a.get("teacher");
  if (!data) throw StunError("stun train-student: --data STRUCT_DIR is required");
  if (!teacher) throw StunError("stun train-student: --teacher CKPT is required");
  if (!out) throw StunError("stun train-student: --out DIR is required");
  StudentTrainOptions o;
  set_training_options(o, *data, *out, a);
  o.teacher = *teacher;
  o.loss_form = a.get_or("loss", "reference");
  o.select_by = a.get_or("select", "ece");
  o.init = a.get_or("init", "initial");
  o.variance_init = a.get_or("variance-init", "inside-clamp");
  if (auto p = a.get("pretrained")) o.pretrained = *p;
  o.recall_tolerance = a.get_double("recall-tolerance", 0.01);
  TerminalProgress bar;
  bool header = false;
  auto print_epoch = [&](const StudentEpoch& e) {
    bar.finish();
    if (!header) {
      std::printf("%5s %10s %14s %10s %12s %8s %8s\n", "epoch", "loss", "val recall@1", "val ECE",
                  "sigma^2 mean", "spread", "seconds");
      header = true;
    }
    std::printf("%5d %10.5f %14.3f %10.3f %12.6g %8.2g %8.1f\n", e.epoch + 1, e.loss, e.val_recall1,
                e.val_ece_r1, e.sigma_sq_mean, e.spread, e.seconds);
    std::fflush(stdout);
  };
  o.on_epoch = print_epoch;
  StudentTrainResult r;
  try {
    r = train_student(o, bar.context());
  } catch (const Cancelled&) {
    bar.finish();
    std::cerr << "stun train-student: interrupted; " << (fs::path(*out) / "last.pt").string()
              << " holds where training stopped: continue with --resume\n";
    throw;
  }
  bar.finish();
  print_skipped_images(r.bad_images, o.out_dir);
  if (!header) {
    for (const auto& e : r.epochs) print_epoch(e);
  }
  std::printf("started from %s\n", r.init.c_str());
  std::printf("best: epoch %d -> %s\n", r.best_epoch + 1, r.best_checkpoint.string().c_str());
  if (!r.warning.empty()) std::printf("warning: %s\n", r.warning.c_str());
  return 0;
}

}  // namespace stun::cli
