#pragma once
// `stun experiment table1`: every method of the paper's Table I trained on
// one dataset, the test split embedded by all of them into ONE run file per
// seed, evaluated, and written as Table I (CSV, Markdown, LaTeX) plus the
// nuisance analysis of the synthetic city. Every stage leaves done.json
// (with the settings it was trained with) beside its checkpoints and is
// skipped when re-run with the same settings; other settings are an error
// naming the folder, never a silent reuse. An interrupted stage resumes
// from its last.pt.
//
// Layout of out_dir:
//   seed<S>/<stage>/{best.pt,last.pt,done.json,...}   per method
//   seed<S>/run.h5, seed<S>/table1.{csv,md,tex}, seed<S>/nuisance.{csv,md}
//   table1.{csv,md,tex}   mean (and, with several seeds, +- standard deviation)
//   nuisance.{csv,md}     Spearman rho of uncertainty vs. each nuisance, mean over seeds
//   pretrain/{best.pt,...} with pretraining: the net every seed's teachers
//                          are fine-tuned from and its students start from
//
// This header has no torch: the CLI and GUI include it.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "core/io/place_dataset.h"
#include "core/jobs/derived_methods.h"
#include "core/jobs/evaluate_run.h"
#include "core/jobs/nuisance_analysis.h"
#include "core/model/presets.h"
#include "core/util/progress.h"

namespace stun {

// The methods, in the paper's row order, then the contrastive and quadruplet
// teachers (so that the student-vs-teacher claim can be checked per loss):
// run-file name, kind and row label.
struct Table1Method {
  // triplet, mc_dropout, pfe, pfe_mls, btl, stun, stun_contrastive, stun_quadruplet,
  // then (not in the paper's table) teacher_contrastive, teacher_quadruplet
  std::string name;
  std::string kind;       // teacher, mc_dropout, pfe, pfe_mls, btl, stun
  std::string label;      // the paper's row label
  bool ablation = false;  // a row of the student ablation, not of Table I
};
const std::vector<Table1Method>& table1_methods();

// The row label of a run-file method name (its own name when not a Table I
// method); a derived method's is its base's with the kind: "Standard
// Triplet (SUE)".
std::string table1_label(const std::string& name);

// The rows an experiment trains and embeds by default: "table1" (the
// paper's rows and the two extra teachers) or "ablation" (the triplet
// teacher and the STUN student from its initial weights or from the
// trained teacher, with the reference or the gaussian-nll loss, each at the
// epoch chosen by validation ECE and at its last epoch). Throws StunError
// for another name.
std::vector<std::string> experiment_methods(const std::string& experiment);

// L2, PA and SUE of the triplet teacher ("triplet:l2", "triplet:pa",
// "triplet:sue").
DerivedOptions default_table1_derived();

struct Table1Options {
  // "table1" or "ablation": the default rows (experiment_methods), the
  // columns (the ablation's: r@1, ECE r@1 with zoomed and equal-mass bins,
  // cleaning +, AUSE and the uncertainty's spread and range) and the file
  // names (seed<S>/run.h5 and table1.* or seed<S>/ablation.h5 and
  // ablation.*). Both share the seed folders' trained stages.
  std::string experiment = "table1";
  PlaceDataset train, val, test;  // image roots set
  Preset preset;
  std::vector<uint64_t> seeds{1};
  std::filesystem::path out_dir;
  // Checkpoints to use for the first seed's triplet teacher / STUN student
  // instead of training them (empty: train).
  std::filesystem::path reuse_teacher, reuse_student;
  // The synthetic city's per-query nuisances of the test split (empty or
  // missing: no nuisance analysis).
  std::filesystem::path nuisance_csv;
  // Run-file names of the methods to train and embed (table1_methods()
  // names); empty: all. The triplet teacher is trained whenever a method
  // needs it (triplet, pfe, pfe_mls, stun).
  std::vector<std::string> methods;
  int mc_passes = 40;
  double dropout_p = 0.2;
  // MC Dropout and BTL start from the seed's trained triplet teacher (as the
  // STUN student and PFE do by construction, and as the paper's methods all
  // start from one pretrained backbone); false: from random weights.
  bool baselines_from_teacher = true;
  // Table I's derived rows (training-free uncertainties, derived_methods.h):
  // by default L2, PA and SUE of the triplet teacher's ranking.
  DerivedOptions derived = default_table1_derived();
  int64_t max_steps_per_epoch = 0;  // 0: full epochs (tests use a few)
  bool skip_bad_images = false;
  // The paper's pretrained start, emulated (its networks start from
  // ImageNet): with a pretraining corpus, a triplet teacher is first trained
  // on it, once for the experiment (out_dir/pretrain, seed pretrain_seed,
  // the same preset), and every teacher of every seed is fine-tuned from it
  // (baselines from scratch included); the students start from it, as they
  // start from their teacher's initial weights. Empty pretrain_data: random
  // starts. The corpus must not overlap the dataset (another synthetic city).
  std::filesystem::path pretrain_data;        // recorded in the stages' settings
  PlaceDataset pretrain_train, pretrain_val;  // image roots set
  uint64_t pretrain_seed = 101;
  // One line per finished stage ("seed 1: mc_dropout trained in 3:12").
  std::function<void(const std::string&)> log;
};

struct Table1SeedResult {
  uint64_t seed = 0;
  std::filesystem::path run_file;
  EvaluatedRun evaluated;
  std::vector<NuisanceRow> nuisance;  // empty without a nuisance file
};

struct Table1Result {
  std::vector<Table1SeedResult> seeds;
  std::string table_markdown;                   // the aggregate Table I as written to table1.md
  std::string nuisance_markdown;                // as written to nuisance.md ("" without one)
  std::map<std::string, double> stage_seconds;  // "seed1/teacher" -> seconds (trained stages)
};

Table1Result run_table1(const Table1Options& options, const JobContext& ctx = {});

// The aggregate table over seeds: per method mean and (several seeds)
// sample standard deviation of r@1/5/10, mAP@1/5/10, AP, ECE of each, and
// the query-cleaning improvement and AUSE.
// `experiment` chooses the columns (Table1Options::experiment).
std::string format_seed_table_csv(const std::vector<Table1SeedResult>& seeds,
                                  const std::string& experiment = "table1");
std::string format_seed_table_markdown(const std::vector<Table1SeedResult>& seeds,
                                       const std::string& experiment = "table1");
std::string format_seed_table_latex(const std::vector<Table1SeedResult>& seeds,
                                    const std::string& experiment = "table1");

}  // namespace stun
