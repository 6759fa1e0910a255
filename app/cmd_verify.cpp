// stun verify: geometric verification of a method's top-k with local
// features (core/jobs/verify_job.h), stored in the run file.

#include <iostream>
#include <memory>

#include "app/commands.h"
#include "app/print_metrics.h"
#include "app/terminal.h"
#include "core/jobs/derived_methods.h"
#include "core/jobs/evaluate_run.h"
#include "core/jobs/verify_job.h"
#include "core/util/text.h"

namespace stun::cli {
namespace {

struct VerifyArgs {
  std::string run;
  VerifyRequest request;
};

int run_verify(const VerifyArgs& a) {
  TerminalProgress bar;
  const VerifyResult res = verify_run_file(a.run, a.request.options(), bar.context());
  bar.finish();
  for (const std::string& n : res.notes)
    std::cout << "warning: " << shown(n, Newlines::Keep) << "\n";
  for (const std::string& line : res.summary()) std::cout << shown(line) << "\n";
  std::cout << "run file: " << shown(a.run) << " (/verification/" << shown(res.record.method)
            << ", " << res.record.inliers.rows << "x" << res.record.inliers.cols << ")\n\n";
  // The method beside the two derived from its verification.
  RunFile run = read_run_file(a.run, viewing_options());
  DerivedOptions d;
  d.kinds.clear();
  (void)add_derived_methods(run, d);
  EvaluateRunOptions ro;
  const std::string& m = res.record.method;
  ro.methods = {m, m + ":inliers", m + ":rerank"};
  print_evaluation(std::cout, evaluate_run(run, ro));
  return 0;
}

}  // namespace

Run define_verify(CLI::App& cmd) {
  describe(cmd,
           "Geometric verification of a method's matches: SIFT (or ORB) features of every query\n"
           "and of every database image in its top-k, ratio-test matches and a robust fit\n"
           "(USAC MAGSAC++, a fundamental matrix or a homography) for each query and each of\n"
           "its k matches. The inlier counts are stored in the run file (/verification/METHOD),\n"
           "from which every command derives METHOD:inliers (u = 1/(1 + inliers of the top-1))\n"
           "and METHOD:rerank (the top-k re-ordered by inliers). Features and verified pairs\n"
           "are cached (--cache), so a stopped run resumes and a rerun reads them.");
  auto a = std::make_shared<VerifyArgs>();
  CliOptions o(cmd);
  o.positional("RUN", a->run, "the run file (.h5); its verification is added or replaced");
  a->request.describe(o);
  return [a] { return run_verify(*a); };
}

}  // namespace stun::cli
