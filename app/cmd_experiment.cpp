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
#include <sstream>

#include <QApplication>

#include "app/args.h"
#include "app/commands.h"
#include "app/dataset_args.h"
#include "app/derived_args.h"
#include "app/print_metrics.h"
#include "app/qt_app.h"
#include "app/terminal.h"
#include "core/io/run_file.h"
#include "core/jobs/experiment.h"
#include "core/util/error.h"
#include "ui/report/report_writer.h"

namespace stun::cli {
namespace fs = std::filesystem;
namespace {

std::vector<uint64_t> parse_seeds(const std::string& text) {
  std::vector<uint64_t> out;
  for (int v : parse_int_list(text, "--seeds")) {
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

// The experiment named by the one positional: table1 or ablation.
std::string experiment_name(const Args& a) {
  if (a.positionals().size() != 1 ||
      (a.positionals()[0] != "table1" && a.positionals()[0] != "ablation")) {
    throw StunError(
        "stun experiment: give the experiment to run: 'stun experiment table1 ...' or 'stun "
        "experiment ablation ...'");
  }
  return a.positionals()[0];
}

// The options of run_table1 from the command line (all but the log).
Table1Options table1_options(const Args& a, const std::string& experiment, const std::string& data,
                             const std::string& out) {
  Table1Options o;
  o.experiment = experiment;
  o.train = split_from(data, "train", a);
  o.val = split_from(data, "val", a);
  o.test = split_from(data, "test", a);
  o.preset = preset_from_args(a);
  o.seeds = parse_seeds(a.get_or("seeds", "1"));
  o.out_dir = out;
  o.reuse_teacher = a.get_or("reuse-teacher", "");
  o.reuse_student = a.get_or("reuse-student", "");
  o.nuisance_csv = nuisance_file(data);
  if (auto m = a.get("methods")) o.methods = split_list(*m);
  o.baselines_from_teacher = !a.has("baselines-from-scratch");
  o.mc_passes = int(a.get_int("mc-passes", 40));
  o.dropout_p = a.get_double("dropout", 0.2);
  o.max_steps_per_epoch = a.get_int("max-steps", 0);
  o.skip_bad_images = a.has("skip-bad-images");
  o.derived = derived_options(a, default_table1_derived().bases);
  if (!a.has("derived-from")) o.derived.explicit_bases = true;
  return o;
}

// Prints each seed's evaluation, the table and (table1) the nuisance analysis.
void print_results(const Table1Result& r, const std::string& experiment, const std::string& out) {
  for (const auto& s : r.seeds) {
    std::cout << "\nseed " << s.seed << " (" << s.run_file.string() << "):\n";
    print_evaluation(std::cout, s.evaluated);
  }
  std::cout << "\n"
            << (experiment == "table1" ? "Table I" : "The student ablation") << " ("
            << (fs::path(out) / (experiment + ".md")).string() << "):\n\n"
            << r.table_markdown;
  if (experiment == "table1" && !r.nuisance_markdown.empty()) {
    std::cout << "\nSpearman rank correlation of uncertainty with the query nuisances ("
              << (fs::path(out) / "nuisance.md").string() << "):\n\n"
              << r.nuisance_markdown;
  } else if (experiment == "table1") {
    std::cout << "\n(no *_test_queries.csv beside the structure files: no nuisance analysis)\n";
  }
}

// Writes the report of the first seed's run (with table1's derived rows) to OUT/report.
void write_experiment_report(const std::string& platform, const Table1Options& o,
                             const Table1Result& r, const std::string& out, TerminalProgress& bar) {
  std::unique_ptr<QApplication> app = make_application(platform);
  RunFile run = read_run_file(r.seeds.front().run_file);
  if (o.experiment == "table1") {
    DerivedOptions d = o.derived;
    d.bases.erase(std::remove_if(d.bases.begin(), d.bases.end(),
                                 [&](const std::string& b) { return !run.find_method(b); }),
                  d.bases.end());
    add_derived(run, d, std::cout);
  }
  ui::ReportOptions ro;
  ro.out = fs::path(out) / "report";
  ro.source = r.seeds.front().run_file.string();
  const ui::ReportSummary s = ui::write_report(run, ro, bar.context());
  bar.finish();
  std::cout << "\nreport: " << s.num_figures << " figures -> " << (ro.out / "index.html").string()
            << "\n";
}

}  // namespace

int cmd_experiment(const Argv& argv) {
  Args a(
      "experiment",
      "stun experiment table1|ablation --data STRUCT_DIR --out DIR [--preset cpu] "
      "[--seeds 1,2,3] [--reuse-teacher CKPT] [--reuse-student CKPT]",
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
      "Re-running reuses every finished stage (done.json) and resumes an interrupted one.",
      {{"data", "STRUCT_DIR", "folder with <name>_{train,val,test}.mat (or a dataset folder)"},
       {"db-root", "DIR", "database image root (default: the dataset's database/ folder)"},
       {"q-root", "DIR", "query image root (default: the dataset's queries/ folder)"},
       {"out", "DIR", "output folder"},
       {"preset", "NAME", "paper, cpu (default) or tiny"},
       {"set", "FIELD=VALUE", "override a preset field, e.g. epochs=3", true},
       {"seeds", "LIST", "comma-separated seeds (default 1)"},
       {"reuse-teacher", "CKPT", "the first seed's triplet teacher instead of training one"},
       {"reuse-student", "CKPT", "the first seed's STUN student instead of training one"},
       {"methods", "LIST",
        "comma-separated subset: triplet, mc_dropout, pfe, pfe_mls, btl, stun, "
        "stun_contrastive, stun_quadruplet, teacher_contrastive, teacher_quadruplet, and the "
        "ablation's stun_last, stun_trained_init(_last), stun_nll(_last) (default: the "
        "experiment's rows)"},
       {"mc-passes", "N", "MC Dropout passes at test time (default 40)"},
       {"dropout", "P", "MC Dropout probability (default 0.2)"},
       {"baselines-from-scratch", "",
        "train MC Dropout and BTL from random weights (default: from the triplet teacher's, "
        "as STUN and PFE start)"},
       {"max-steps", "N", "at most N batches per training epoch (smoke runs; default: all)"},
       {"skip-bad-images", "", "train without missing or undecodable images"},
       {"no-report", "", "skip the figures and HTML report"},
       {"platform", "NAME", "Qt platform for the report (default: offscreen without display)"}});
  for (OptionSpec& o : derived_option_specs("triplet, the triplet teacher; table1 only"))
    a.add_option(std::move(o));
  if (!a.parse(argv)) return 0;
  const std::string experiment = experiment_name(a);
  auto data = a.get("data"), out = a.get("out");
  if (!data) throw StunError("stun experiment " + experiment + ": --data STRUCT_DIR is required");
  if (!out) throw StunError("stun experiment " + experiment + ": --out DIR is required");
  const auto t_start = std::chrono::steady_clock::now();
  Table1Options o = table1_options(a, experiment, *data, *out);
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
  print_results(r, experiment, *out);
  if (!a.has("no-report")) write_experiment_report(a.get_or("platform", ""), o, r, *out, bar);
  const double secs =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  std::printf("total time %d:%02d\n", int(secs) / 60, int(secs) % 60);
  return 0;
}

}  // namespace stun::cli
