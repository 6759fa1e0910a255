// stun import: peers' result files into a run file. Today: the released
// STUN evaluation's result pickle (docs/formats.md, "Released STUN result
// pickle"), with the split's structure file.

#include <filesystem>
#include <iostream>
#include <memory>

#include "app/commands.h"
#include "app/terminal.h"
#include "core/io/run_file.h"
#include "core/jobs/stun_pickle.h"
#include "core/util/error.h"
#include "core/util/text.h"

namespace stun::cli {
namespace {

// stun import's options, each field its default.
struct ImportArgs {
  std::string kind;  // KIND: stun-pickle
  std::string file;  // PICKLE
  std::filesystem::path data, out;
  std::filesystem::path db_root, q_root;  // empty: beside the structure file
  StunPickleImport im;                    // --name, --kind
};

int run_import(ImportArgs& a) {
  TerminalProgress bar;
  const RunFile run = import_stun_pickle(a.file, a.data, a.db_root, a.q_root, a.im, bar.context());
  bar.finish();
  write_run_file(a.out, run);
  const MethodRecord& m = run.methods.front();
  std::cout << "run file: " << shown(a.out.string()) << " (" << run.dataset.num_db()
            << " database images, " << run.dataset.num_queries() << " queries; method "
            << shown(m.name) << ", D = " << m.dim << ", Ds = " << m.sigma_dim
            << ", K = " << m.retrieval.k() << ")\n";
  for (const auto& n : a.im.notes) std::cout << "note: " << shown(n) << "\n";
  return 0;
}

}  // namespace

Run define_import(CLI::App& cmd) {
  describe(cmd,
           "KIND is the kind of file (today stun-pickle only), PICKLE the file.\n"
           "stun-pickle: the released STUN evaluation's result pickle (nine objects: mu_q, mu_db,\n"
           "sigma_q, sigma_db, preds, dists, gt, whole_mu, whole_var; SUE reads and writes the\n"
           "same) with its split's NetVLAD structure file, into a run file: every query's\n"
           "descriptors and variances, the pickle's own top-K for the queries with a positive\n"
           "(so its numbers are reproduced), an exact kNN for the culled ones. Checks that the\n"
           "counts, dimensions and the culled queries' order match the structure file. The\n"
           "pickle is read by the project's bounded unpickler: only numpy arrays, nothing is\n"
           "imported or executed.");
  auto a = std::make_shared<ImportArgs>();
  using Doc = OptionDoc;
  CliOptions o(cmd);
  // A fixed set, checked before the required options: 'stun import msls F'
  // is told which kind there is.
  o.positional("KIND", a->kind, "the kind of file: stun-pickle (the only kind today)", true,
               {"stun-pickle"});
  o.positional("PICKLE", a->file, "the file to import");
  o.path(Doc("data", "STRUCT_FILE", "the split's structure file (e.g. pitts30k_test.mat)")
             .must_be_given(),
         a->data);
  o.path(Doc("out", "FILE", "the run file to write").must_be_given(), a->out);
  o.text(Doc("name", "NAME", "the method's name in the run file"), a->im.name);
  o.text(Doc("kind", "KIND", "its kind: stun, btl, pfe, mc_dropout, external"), a->im.kind);
  o.path(Doc("db-root", "DIR", "database image folder (default: beside the structure file)"),
         a->db_root);
  o.path(Doc("q-root", "DIR", "query image folder (default: beside the structure file)"),
         a->q_root);
  return [a] { return run_import(*a); };
}

}  // namespace stun::cli
