// The training options, described once (core/util/options.h): the CLI's
// train commands and the GUI's Train dialog bind to these.

#include "core/jobs/train_job.h"
#include "core/model/presets.h"
#include "core/util/error.h"

namespace stun {

namespace {

using Doc = OptionDoc;

// The dataset, preset, output and run control every trainer shares; the
// GUI's dialog shows the first few.
void describe_common(TrainRequest& r, OptionSink& s, bool gui) {
  s.path(Doc("data", "STRUCT_DIR",
             "dataset folder (structure/, database/, queries/) or a folder with "
             "<name>_train.mat and <name>_val.mat")
             .must_be_given(),
         r.data);
  if (!gui) {
    s.path(Doc("db-root", "DIR", "database image root (empty: the dataset's database/ folder)"),
           r.db_root);
    s.path(Doc("q-root", "DIR", "query image root (empty: the dataset's queries/ folder)"),
           r.q_root);
  }
  s.path(Doc("out", "DIR", "output folder for checkpoints and curves").must_be_given(), r.out_dir);
  s.text(Doc("preset", "NAME", "the training preset: every number a run needs", preset_names()),
         r.preset);
  s.integer(Doc("epochs", "N",
                "epochs to train (0: the preset's; its student epochs for a student or PFE)")
                .at_least(0),
            r.epochs);
  if (!gui) {
    s.texts(Doc("set", "FIELD=VALUE",
                "override a preset field, e.g. epochs=5 or learning_rate=3e-4 (repeatable)"),
            r.overrides);
    s.integer(Doc("seed", "S", "random seed").at_least(0), r.seed);
    s.integer(
        Doc("max-steps", "N", "at most N batches per epoch (0: all; for smoke runs)").at_least(0),
        r.max_steps_per_epoch);
    s.flag(Doc("skip-bad-images", "",
               "train without missing or undecodable images (default: stop and list them)"),
           r.skip_bad_images);
  }
  s.flag(Doc("resume", "", "continue from the output folder's last.pt (also after Ctrl-C)"),
         r.resume);
}

Doc teacher_loss_doc() {
  return Doc("loss", "NAME", "the teacher's metric-learning loss",
             {"contrastive", "triplet", "quadruplet"});
}

void describe_student(TrainRequest& r, OptionSink& s) {
  s.text(Doc("loss", "FORM",
             "reference (the released code's loss) or gaussian-nll (the paper's equation)",
             {"reference", "gaussian-nll"}),
         r.student_loss);
  s.text(Doc("select", "BY",
             "the kept epoch: the lowest validation ECE among the epochs near the best "
             "recall@1 (ece), or the best recall@1 (recall)",
             {"ece", "recall"}),
         r.select);
  s.text(Doc("init", "FROM",
             "initial (the teacher's initial weights: ImageNet or its seeded random "
             "initialisation) or trained-teacher (the trained teacher's weights)",
             {"initial", "trained-teacher"}),
         r.init);
  s.text(Doc("variance-init", "HOW",
             "inside-clamp (the head starts where the released loss trains it) or pytorch "
             "(PyTorch's default, as the released code: the head gets no gradient)",
             {"inside-clamp", "pytorch"}),
         r.variance_init);
  s.path(Doc("pretrained", "FILE",
             "ImageNet weights the teacher started from (empty: as its sidecar records)"),
         r.pretrained);
  s.real(Doc("recall-tolerance", "T",
             "--select ece: choose among the epochs within T of the best recall@1")
             .in_range(0, 1),
         r.recall_tolerance);
}

}  // namespace

void describe_train_request(const std::string& command, TrainRequest& r, OptionSink& s) {
  if (command == "train-teacher") {
    describe_common(r, s, false);
    s.text(teacher_loss_doc(), r.loss);
    s.path(Doc("pretrained", "FILE",
               "initial weights: a torchvision resnet state_dict or a STUN checkpoint"),
           r.pretrained);
    describe_dist_options(r.dist, s);
    return;
  }
  if (command == "train-student") {
    describe_common(r, s, false);
    s.path(Doc("teacher", "CKPT",
               "the trained teacher (this project's checkpoint or a torch.save file)")
               .must_be_given(),
           r.teacher);
    describe_student(r, s);
    describe_dist_options(r.dist, s);
    return;
  }
  if (command == "train-baseline") {
    s.text(Doc("method", "NAME", "the baseline to train", {"mc-dropout", "pfe", "btl"})
               .must_be_given(),
           r.method);
    describe_common(r, s, false);
    s.path(Doc("teacher", "CKPT",
               "pfe: the trained teacher to freeze (required); mc-dropout, btl: the weights to "
               "start from (empty: random)"),
           r.teacher);
    s.real(Doc("dropout", "P", "mc-dropout: the dropout probability").in_range(0, 0.95), r.dropout);
    describe_dist_options(r.dist, s);
    return;
  }
  if (command == "gui") {
    s.text(Doc("method", "NAME", "what to train", trainable_methods()), r.method);
    describe_common(r, s, true);
    s.path(Doc("teacher", "CKPT", "the trained teacher a student or PFE head learns from"),
           r.teacher);
    s.text(teacher_loss_doc(), r.loss);
    return;
  }
  throw StunError("no training options for '" + command + "'");
}

}  // namespace stun
