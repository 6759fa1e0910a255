// stun experiment table1|ablation: every method of the paper's Table I (or
// the student ablation) on one dataset, one run file per seed, the table,
// the nuisance analysis and the report. The work is core's run_table1; this
// file parses and prints.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

#include <QApplication>

#include "app/commands.h"
#include "app/dataset_args.h"
#include "app/derived_args.h"
#include "app/launcher.h"
#include "app/print_metrics.h"
#include "app/qt_app.h"
#include "app/terminal.h"
#include "core/io/run_file.h"
#include "core/jobs/experiment.h"
#include "core/util/error.h"
#include "core/util/text.h"
#include "ui/report/report_writer.h"

namespace stun::cli {
namespace fs = std::filesystem;
namespace {

std::vector<uint64_t> parse_seeds(const std::string& text) {
  std::vector<uint64_t> out;
  for (int v : parse_int_list(text, "seeds")) {
    if (v < 0) throw StunError("--seeds: a seed must not be negative, got " + std::to_string(v));
    out.push_back(uint64_t(v));
  }
  if (out.empty()) throw StunError("--seeds: give at least one seed");
  return out;
}

// The synthetic city's query nuisances of the test split: *_test_queries.csv
// beside the structure files (empty when there is none, e.g. Pittsburgh).
fs::path nuisance_file(const fs::path& data) {
  std::error_code ec;
  fs::path dir = data;
  if (fs::is_directory(dir / "structure", ec)) dir /= "structure";
  if (!fs::is_directory(dir, ec)) return {};
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    const std::string suffix = "_test_queries.csv";
    if (n.size() > suffix.size() && n.compare(n.size() - suffix.size(), suffix.size(), suffix) == 0)
      return e.path();
  }
  return {};
}

std::string join(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& s : items) out += (out.empty() ? "" : ",") + s;
  return out;
}

// The command line of `stun experiment`: Table1Options (its defaults are
// the options'), the dataset, the preset by name with its overrides, and
// the lists that become its fields, as text initialised from them.
struct ExperimentArgs {
  Table1Options options;
  fs::path data, db_root, q_root, pretrain_data;
  int64_t pretrain_seed = int64_t(options.pretrain_seed);
  std::string preset = "cpu";
  std::vector<std::string> overrides;  // --set FIELD=VALUE
  std::string seeds, methods;
  DerivedArgs derived;            // --derived, --derived-from, --sue-*
  const CLI::App* cmd = nullptr;  // where they were given
  bool baselines_from_scratch = false;
  bool no_report = false;
  std::string platform;  // empty: make_application's choice

  ExperimentArgs() {
    for (uint64_t s : options.seeds) seeds += (seeds.empty() ? "" : ",") + std::to_string(s);
    methods = join(options.methods);
    derived.kinds.clear();
    for (DerivedKind k : options.derived.kinds)
      derived.kinds += (derived.kinds.empty() ? "" : ",") + to_string(k);
    derived.sue = options.derived.sue;
  }
};

// The experiment the positional names: table1 or ablation.
// The options of run_table1 from the command line (all but the log).
Table1Options table1_options(const ExperimentArgs& a) {
  Table1Options o = a.options;
  o.train = split_from(a.data, "train", a.db_root, a.q_root);
  o.val = split_from(a.data, "val", a.db_root, a.q_root);
  o.test = split_from(a.data, "test", a.db_root, a.q_root);
  o.preset = preset_with(a.preset, a.overrides);
  o.seeds = parse_seeds(a.seeds);
  o.nuisance_csv = nuisance_file(a.data);
  if (!a.pretrain_data.empty()) {
    o.pretrain_data = a.pretrain_data;
    o.pretrain_seed = uint64_t(a.pretrain_seed);
    o.pretrain_train = split_from(a.pretrain_data, "train", {}, {});
    o.pretrain_val = split_from(a.pretrain_data, "val", {}, {});
  }
  o.methods = split_list(a.methods);
  if (a.baselines_from_scratch) o.baselines_from_teacher = false;
  o.derived = derived_options(*a.cmd, a.derived, a.options.derived.bases);
  return o;
}

// Prints each seed's evaluation, the table and (table1) the nuisance analysis.
void print_results(const Table1Result& r, const std::string& experiment, const fs::path& out) {
  for (const auto& s : r.seeds) {
    std::cout << "\nseed " << s.seed << " (" << s.run_file.string() << "):\n";
    print_evaluation(std::cout, s.evaluated);
  }
  std::cout << "\n"
            << (experiment == "table1" ? "Table I" : "The student ablation") << " ("
            << (out / (experiment + ".md")).string() << "):\n\n"
            << r.table_markdown;
  if (experiment == "table1" && !r.nuisance_markdown.empty()) {
    std::cout << "\nSpearman rank correlation of uncertainty with the query nuisances ("
              << (out / "nuisance.md").string() << "):\n\n"
              << r.nuisance_markdown;
  } else if (experiment == "table1") {
    std::cout << "\n(no *_test_queries.csv beside the structure files: no nuisance analysis)\n";
  }
}

// Writes the report of the first seed's run (with table1's derived rows) to OUT/report.
void write_experiment_report(const std::string& platform, const Table1Options& o,
                             const Table1Result& r, const fs::path& out, TerminalProgress& bar) {
  std::unique_ptr<QApplication> app = make_application(platform);
  RunFile run = read_run_file(r.seeds.front().run_file);
  if (o.experiment == "table1") {
    DerivedOptions d = o.derived;
    d.bases.erase(std::remove_if(d.bases.begin(), d.bases.end(),
                                 [&](const std::string& b) { return !run.find_method(b); }),
                  d.bases.end());
    for (const std::string& n : add_derived_methods(run, d))
      std::cout << "note: " << shown(n) << "\n";
  }
  ui::ReportOptions ro;
  ro.out = out / "report";
  ro.source = r.seeds.front().run_file.string();
  const ui::ReportSummary s = ui::write_report(run, ro, bar.context());
  bar.finish();
  std::cout << "\nreport: " << s.num_figures << " figures -> " << (ro.out / "index.html").string()
            << "\n";
}

int run_experiment(const ExperimentArgs& a) {
  const auto t_start = std::chrono::steady_clock::now();
  Table1Options o = table1_options(a);
  TerminalProgress bar;
  o.log = [&](const std::string& line) {
    bar.finish();
    std::cout << line << "\n" << std::flush;
  };
  Table1Result r;
  try {
    r = run_table1(o, bar.context());
  } catch (const Cancelled&) {
    bar.finish();
    std::cerr << "stun experiment: interrupted; re-run the same command to continue\n";
    throw;
  }
  bar.finish();
  print_results(r, o.experiment, o.out_dir);
  if (!a.no_report) write_experiment_report(a.platform, o, r, o.out_dir, bar);
  const double secs =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  std::printf("total time %d:%02d\n", int(secs) / 60, int(secs) % 60);
  return 0;
}

}  // namespace

Run define_experiment(CLI::App& cmd) {
  describe(
      cmd,
      "table1: trains every method of the paper's Table I on the dataset (triplet teacher,\n"
      "MC Dropout, PFE, BTL, STUN with triplet, contrastive and quadruplet teachers), embeds\n"
      "the test split with all of them into one run file per seed (DIR/seed<S>/run.h5, PFE\n"
      "twice: by L2 and ranked by MLS), and writes Table I as DIR/table1.{csv,md,tex} (mean\n"
      "and standard deviation over seeds), per seed DIR/seed<S>/table1.*, the Spearman rank\n"
      "correlation of each method's uncertainty with the synthetic city's query nuisances\n"
      "(DIR/nuisance.{csv,md}), and the report of the first seed's run (DIR/report).\n"
      "ablation: the triplet teacher and the STUN student from its initial weights (the\n"
      "default) or from the trained teacher, with the reference or the gaussian-nll loss, each\n"
      "at the epoch chosen by validation ECE and at its last epoch, into DIR/seed<S>/ablation.h5\n"
      "and DIR/ablation.{csv,md,tex}: r@1, ECE r@1 (zoomed and equal-mass bins), cleaning +,\n"
      "AUSE and the spread and range of the uncertainty. Both share DIR's trained stages.\n"
      "Re-running reuses every finished stage (done.json) and resumes an interrupted one.");
  auto a = std::make_shared<ExperimentArgs>();
  Table1Options& t = a->options;
  CliOptions options(cmd);
  options.positional("EXPERIMENT", t.experiment,
                     "table1 (the paper's Table I) or ablation (the student ablation)", true,
                     {"table1", "ablation"});
  options.path(OptionDoc("data", "STRUCT_DIR",
                         "folder with <name>_{train,val,test}.mat (or a dataset folder)")
                   .must_be_given(),
               a->data);
  options.path(
      OptionDoc("db-root", "DIR", "database image root (empty: the dataset's database/ folder)"),
      a->db_root);
  options.path(
      OptionDoc("q-root", "DIR", "query image root (empty: the dataset's queries/ folder)"),
      a->q_root);
  options.path(OptionDoc("out", "DIR", "output folder").must_be_given(), t.out_dir);
  options.text(OptionDoc("preset", "NAME", "training preset", preset_names()), a->preset);
  options.texts(
      OptionDoc("set", "FIELD=VALUE", "override a preset field, e.g. epochs=3 (repeatable)"),
      a->overrides);
  options.text(OptionDoc("seeds", "LIST", "comma-separated seeds"), a->seeds);
  options.path(OptionDoc("reuse-teacher", "CKPT",
                         "the first seed's triplet teacher instead of training one"),
               t.reuse_teacher);
  options.path(
      OptionDoc("reuse-student", "CKPT", "the first seed's STUN student instead of training one"),
      t.reuse_student);
  options.text(OptionDoc("methods", "LIST",
                         "comma-separated subset: triplet, mc_dropout, pfe, pfe_mls, btl, stun, "
                         "stun_contrastive, stun_quadruplet, teacher_contrastive, "
                         "teacher_quadruplet, and the ablation's stun_last, "
                         "stun_trained_init(_last), stun_nll(_last)"),
               a->methods);
  cmd.get_option("--methods")->default_str("the experiment's rows");
  options.path(OptionDoc("pretrain-data", "STRUCT_DIR",
                         "pretrain on this disjoint corpus first (e.g. another synthetic city): "
                         "every teacher is fine-tuned from it and every student starts from it, "
                         "as the paper's start from ImageNet (empty: random starts)"),
               a->pretrain_data);
  options.integer(OptionDoc("pretrain-seed", "S", "seed of the pretraining").at_least(0),
                  a->pretrain_seed);
  options.integer(OptionDoc("mc-passes", "N", "MC Dropout passes at test time"), t.mc_passes);
  options.real(OptionDoc("dropout", "P", "MC Dropout probability"), t.dropout_p);
  options.flag(OptionDoc("baselines-from-scratch", "",
                         "train MC Dropout and BTL from random weights (default: from the triplet "
                         "teacher's, as STUN and PFE start)"),
               a->baselines_from_scratch);
  options.integer(
      OptionDoc("max-steps", "N", "at most N batches per training epoch (0: all; for smoke runs)"),
      t.max_steps_per_epoch);
  options.flag(OptionDoc("skip-bad-images", "", "train without missing or undecodable images"),
               t.skip_bad_images);
  options.flag(OptionDoc("no-report", "", "skip the figures and HTML report"), a->no_report);
  options.text(OptionDoc("platform", "NAME", "Qt platform for the report"), a->platform);
  cmd.get_option("--platform")->default_str("offscreen without display");
  describe_derived_args(a->derived, options,
                        join(a->options.derived.bases) + ", the triplet teacher; table1 only");
  a->cmd = &cmd;
  return [a] {
    refuse_distributed_environment("stun experiment");
    return run_experiment(*a);
  };
}

}  // namespace stun::cli
