// stun decide: accept thresholds with a guaranteed false discovery rate,
// per method (core/jobs/decide.h).

#include <filesystem>
#include <iostream>
#include <memory>

#include "app/commands.h"
#include "app/derived_args.h"
#include "app/terminal.h"
#include "core/io/run_file.h"
#include "core/jobs/decide.h"
#include "core/jobs/evaluate_run.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/json_text.h"
#include "core/util/text.h"

namespace stun::cli {
namespace fs = std::filesystem;
namespace {

struct DecideArgs {
  std::string run;  // RUN: the run under study
  std::string calibration;
  std::string methods;
  double radius = 0;
  DecideOptions options;
  int64_t seed = 1;
  fs::path json;
  DerivedArgs derived;
  const CLI::App* cmd = nullptr;

  bool has(const std::string& option) const { return given(*cmd, option); }
};

// A run file read and evaluated as `stun eval` would, derived methods added.
EvaluatedRun evaluated(RunFile& run, const DecideArgs& a, const JobContext& ctx) {
  add_derived(run, derived_options(*a.cmd, a.derived), std::cout);
  EvaluateRunOptions ro;
  if (a.has("radius")) ro.radius_m = a.radius;
  if (a.has("methods")) ro.methods = split_list(a.methods);
  return evaluate_run(run, ro, ctx);
}

int run_decide(const DecideArgs& a) {
  if (a.has("calibration") && (a.has("repeats") || a.has("seed")))
    throw StunError(
        "stun decide: --repeats and --seed split one run; with --calibration they do not apply");
  TerminalProgress bar;
  RunFile study_run = read_run_file(a.run, viewing_options());
  const EvaluatedRun study = evaluated(study_run, a, bar.context());
  DecideResult result;
  if (a.has("calibration")) {
    RunFile cal_run = read_run_file(a.calibration, viewing_options());
    const EvaluatedRun cal = evaluated(cal_run, a, bar.context());
    bar.finish();
    result = decide(cal_run, cal, study_run, study, a.options);
    std::cout << "calibration: " << shown(a.calibration) << " (" << shown(cal.info.split)
              << "), under study: " << shown(a.run) << " (" << shown(study.info.split) << ")\n";
  } else {
    bar.finish();
    DecideOptions split = a.options;
    split.seed = uint64_t(a.seed);
    result = decide_by_splits(study, split);
    std::cout << "one run, " << shown(a.run)
              << ": each rule calibrated on a random half of the queries and applied to the "
                 "other half (give --calibration VAL.h5 to calibrate on another split)\n";
  }
  std::cout << format_decisions(result);
  if (a.has("json")) {
    write_text_atomically(a.json, json_text(result.to_json(), 2) + "\n");
    std::cout << "decisions JSON: " << shown(a.json.string()) << "\n";
  }
  return 0;
}

}  // namespace

Run define_decide(CLI::App& cmd) {
  describe(cmd,
           "For each method, which top-1 matches to accept so that the false discovery rate\n"
           "(wrong matches among the accepted) is at most --alpha: conformal selection (Jin and\n"
           "Candes, JMLR 2023; the expected FDR is at most alpha) and one fixed threshold\n"
           "(learn-then-test with Clopper-Pearson bounds; with probability 1 - delta its FDR is\n"
           "at most alpha), calibrated on --calibration (the validation split of the same\n"
           "dataset, embedded with the same models) and applied to RUN. Without --calibration,\n"
           "RUN's queries are split in half at random, --repeats times. Prints, per method and\n"
           "rule, the threshold, the accepted fraction, the realized FDR and the power (the\n"
           "share of correct matches accepted).");
  auto a = std::make_shared<DecideArgs>();
  a->cmd = &cmd;
  using Doc = OptionDoc;
  CliOptions o(cmd);
  o.positional("RUN", a->run, "the run file under study (.h5)");
  o.text(Doc("calibration", "RUN",
             "the calibration run: another split of the same dataset, the same methods"),
         a->calibration);
  o.text(Doc("methods", "LIST", "only these methods (comma separated)"), a->methods);
  cmd.get_option("--methods")->default_str("every method");
  o.real(Doc("alpha", "A", "the false discovery rate to guarantee").in_range(1e-6, 0.999999),
         a->options.alpha);
  o.real(Doc("delta", "D", "the fixed threshold's failure probability").in_range(1e-6, 0.999999),
         a->options.delta);
  o.integer(Doc("grid", "G", "candidate thresholds of the fixed rule (calibration quantiles)")
                .in_range(1, 100000),
            a->options.grid);
  o.integer(Doc("repeats", "R", "one run: the random halvings").in_range(1, 100000),
            a->options.repeats);
  o.integer(Doc("seed", "S", "one run: the halvings' seed").at_least(0), a->seed);
  o.real(Doc("radius", "M", "positive radius in metres").at_least(0), a->radius);
  cmd.get_option("--radius")->default_str("the run's");
  o.path(Doc("json", "FILE", "write the decisions as JSON"), a->json);
  describe_derived_args(a->derived, o, "every method without a variance of its own");
  return [a] { return run_decide(*a); };
}

}  // namespace stun::cli
