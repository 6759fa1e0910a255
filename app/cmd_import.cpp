// stun import: peers' result files into a run file. Today: the released
// STUN evaluation's result pickle (formats.md, "Released STUN result
// pickle"), with the split's structure file.

#include <iostream>

#include "app/args.h"
#include "app/commands.h"
#include "app/terminal.h"
#include "core/io/run_file.h"
#include "core/jobs/stun_pickle.h"
#include "core/util/error.h"

namespace stun::cli {

int cmd_import(const Argv& argv) {
  Args a("import",
         "stun import stun-pickle FILE.pickle --data STRUCT.mat --out RUN.h5 [--name NAME] "
         "[--db-root DIR] [--q-root DIR]",
         "stun-pickle: the released STUN evaluation's result pickle (nine objects: mu_q, mu_db,\n"
         "sigma_q, sigma_db, preds, dists, gt, whole_mu, whole_var; SUE reads and writes the\n"
         "same) with its split's NetVLAD structure file, into a run file: every query's\n"
         "descriptors and variances, the pickle's own top-K for the queries with a positive\n"
         "(so its numbers are reproduced), an exact kNN for the culled ones. Checks that the\n"
         "counts, dimensions and the culled queries' order match the structure file. The\n"
         "pickle is read by the project's bounded unpickler: only numpy arrays, nothing is\n"
         "imported or executed.",
         {{"data", "STRUCT_FILE", "the split's structure file (e.g. pitts30k_test.mat)"},
          {"out", "FILE", "the run file to write"},
          {"name", "NAME", "the method's name in the run file (default: stun)"},
          {"kind", "KIND", "its kind: stun (default), btl, pfe, mc_dropout, external"},
          {"db-root", "DIR", "database image folder (default: beside the structure file)"},
          {"q-root", "DIR", "query image folder (default: beside the structure file)"}});
  if (!a.parse(argv)) return 0;
  const auto& pos = a.positionals();
  if (pos.empty() || pos.front() != "stun-pickle")
    throw StunError("stun import: give the kind of file: 'stun import stun-pickle FILE ...'");
  if (pos.size() != 2) throw StunError("stun import stun-pickle: give exactly one pickle file");
  const auto data = a.get("data"), out = a.get("out");
  if (!data) throw StunError("stun import stun-pickle: --data STRUCT_FILE is required");
  if (!out) throw StunError("stun import stun-pickle: --out RUN.h5 is required");
  StunPickleImport im;
  im.name = a.get_or("name", "stun");
  im.kind = a.get_or("kind", "stun");
  TerminalProgress bar;
  const RunFile run = import_stun_pickle(pos[1], *data, a.get_or("db-root", ""),
                                         a.get_or("q-root", ""), im, bar.context());
  bar.finish();
  write_run_file(*out, run);
  const MethodRecord& m = run.methods.front();
  std::cout << "run file: " << *out << " (" << run.dataset.num_db() << " database images, "
            << run.dataset.num_queries() << " queries; method " << m.name << ", D = " << m.dim
            << ", Ds = " << m.sigma_dim << ", K = " << m.retrieval.k() << ")\n";
  for (const auto& n : im.notes) std::cout << "note: " << n << "\n";
  return 0;
}

}  // namespace stun::cli
