// stun train-teacher: train a teacher with NetVLAD-style mining.

#include <cstdio>
#include <filesystem>
#include <iostream>

#include "app/args.h"
#include "app/commands.h"
#include "app/dataset_args.h"
#include "app/terminal.h"
#include "core/io/structure_file.h"
#include "core/train/teacher.h"
#include "core/util/error.h"

namespace stun::cli {
namespace fs = std::filesystem;
int cmd_train_teacher(const Argv& argv) {
  Args a(
      "train-teacher",
      "stun train-teacher --data STRUCT_DIR --out DIR [--loss triplet] [--preset cpu] [--resume]",
      "Trains a teacher (backbone + GeM + L2 head) with a contrastive, triplet or quadruplet loss\n"
      "and the NetVLAD-style mining of the released code: per epoch the embedding cache is\n"
      "refreshed, tuples mined (1000 random + remembered negatives, 10 violating ones per tuple),\n"
      "Adam with weight decay steps over batches, the learning rate decays, and validation\n"
      "recall@1 is measured. Writes DIR/best.pt, DIR/last.pt (resumable after Ctrl-C), their\n"
      "JSON sidecars and DIR/curves.json.",
      {{"data", "STRUCT_DIR",
        "folder with <name>_train.mat and <name>_val.mat (or a dataset folder)"},
       {"db-root", "DIR", "database image root (default: the dataset's database/ folder)"},
       {"q-root", "DIR", "query image root (default: the dataset's queries/ folder)"},
       {"out", "DIR", "output folder for checkpoints and curves"},
       {"loss", "NAME", "contrastive, triplet (default) or quadruplet"},
       {"preset", "NAME", "paper, cpu (default) or tiny"},
       {"set", "FIELD=VALUE", "override a preset field, e.g. epochs=5 or learning_rate=3e-4", true},
       {"pretrained", "FILE",
        "initial weights: a torchvision resnet state_dict or a STUN checkpoint"},
       {"seed", "S", "random seed (default 1)"},
       {"skip-bad-images", "",
        "train without missing or undecodable images (default: stop and list them)"},
       {"resume", "", "continue from DIR/last.pt (also after Ctrl-C mid-epoch)"}});
  if (!a.parse(argv)) return 0;
  auto data = a.get("data"), out = a.get("out");
  if (!data) throw StunError("stun train-teacher: --data STRUCT_DIR is required");
  if (!out) throw StunError("stun train-teacher: --out DIR is required");
  TeacherTrainOptions o;
  set_training_options(o, *data, *out, a);
  o.loss = a.get_or("loss", "triplet");
  o.pretrained = a.get_or("pretrained", "");
  TerminalProgress bar;
  bool header = false;
  auto print_epoch = [&](const EpochRecord& e) {
    bar.finish();
    print_teacher_epoch(e, header);
  };
  o.on_epoch = print_epoch;
  TeacherTrainResult r;
  try {
    r = train_teacher(o, bar.context());
  } catch (const Cancelled&) {
    bar.finish();
    std::cerr << "stun train-teacher: interrupted; " << (fs::path(*out) / "last.pt").string()
              << " holds where training stopped: continue with --resume\n";
    throw;
  }
  bar.finish();
  print_skipped_images(r.bad_images, o.out_dir);
  if (!header) {
    for (const auto& e : r.epochs) print_epoch(e);  // resumed after the last epoch
  }
  std::printf("best: epoch %d, validation recall@1 %.3f -> %s%s\n", r.best_epoch + 1,
              r.best_recall1, r.best_checkpoint.string().c_str(),
              r.stopped_early ? " (stopped early)" : "");
  return 0;
}

}  // namespace stun::cli
