// stun export: a run's method in the files other VPR tools read.

#include <QApplication>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>

#include "app/commands.h"
#include "app/derived_args.h"
#include "app/qt_app.h"
#include "app/terminal.h"
#include "core/io/run_file.h"
#include "core/jobs/derived_methods.h"
#include "core/jobs/evaluate_run.h"
#include "core/jobs/export.h"
#include "core/util/error.h"
#include "core/util/output_set.h"
#include "core/util/text.h"
#include "ui/charts/export.h"
#include "ui/charts/gallery.h"
#include "ui/charts/match_figure.h"
#include "ui/charts/method_data.h"

namespace stun::cli {
namespace {

struct ExportArgs {
  std::string what;    // descriptors | predictions | pairs
  std::string run;     // RUN
  std::string method;  // empty: the run's first
  std::string out;
  std::string format = "csv";
  int64_t k = 0;  // when --k is given; else predictions: all stored, pairs: 5
  bool only_wrong = false;
  bool force = false;
  int64_t most_uncertain = 0;
  std::string queries;  // --queries: these query indices, comma separated
  double dpi = 150.0;
  std::string platform;
  bool local_features = false;
  DerivedArgs derived;
  const CLI::App* cmd = nullptr;  // where they were parsed

  // Whether option `option` (without dashes) was given.
  bool has(const std::string& option) const { return given(*cmd, option); }
};

int export_pairs(const RunFile& run, const std::string& method, const ExportArgs& a) {
  if (!run.find_method(method)) {
    std::string known;
    for (const auto& k : run.methods) known += (known.empty() ? "" : ", ") + k.name;
    throw StunError("no method '" + method + "' in the run (it has: " + known + ")");
  }
  const int64_t k = a.has("k") ? a.k : 5, most = a.most_uncertain;
  if (k < 1 || k > 50) throw StunError("--k must be between 1 and 50, got " + std::to_string(k));
  EvaluateRunOptions eo;
  eo.methods = {method};
  const EvaluatedRun ev = evaluate_run(run, eo);
  const std::vector<ui::MethodData> md = ui::method_data(run, ev);
  if (most > 0 && !md.front().eval->has_uncertainty)
    throw StunError("--most-uncertain: method '" + method + "' has no uncertainty");
  std::vector<int64_t> queries;
  if (a.has("queries")) {
    if (a.only_wrong || most > 0)
      throw StunError("--queries names the queries; --only-wrong and --most-uncertain choose them");
    for (const std::string& t : split_list(a.queries)) {
      char* end = nullptr;
      const long long q = std::strtoll(t.c_str(), &end, 10);
      if (t.empty() || *end != '\0' || q < 0 || q >= run.dataset.num_queries())
        throw StunError("--queries: '" + shown(t) + "' is not a query index (0.." +
                        std::to_string(run.dataset.num_queries() - 1) + ")");
      queries.push_back(q);
    }
  } else {
    queries = ui::queries_to_export(md.front(), a.only_wrong, most);
  }
  OutputFolder folder(a.out, {"stun export pairs", a.run, {"q*.png"}}, a.force);
  auto app = make_application(a.platform);
  folder.begin();
  std::vector<std::filesystem::path> written;
  TerminalProgress bar;
  ui::MissingImages missing;
  // --local-features: the settings of the run's verification of the method
  // (or of its base), else stun verify's defaults.
  const MethodRecord& rec = *run.find_method(method);
  const VerificationRecord* v = run.find_verification(rec.is_derived() ? rec.base : rec.name);
  const FeatureOptions fo = v ? ui::feature_options_from(v->features) : FeatureOptions();
  const MatchOptions mo = v ? ui::match_options_from(v->matching) : MatchOptions();
  for (size_t i = 0; i < queries.size(); ++i) {
    bar.context().report("pairs", double(i), double(queries.size()));
    char name[32];
    std::snprintf(name, sizeof name, "q%06lld.png", (long long)queries[i]);
    if (a.local_features) {
      const int64_t q = queries[i], db = rec.retrieval.preds(q, 0);
      const PlaceDataset& d = run.dataset;
      const ui::MatchPair pair =
          ui::match_pair(dataset_image_path(d.q_root, d.q_images[size_t(q)]).string(),
                         dataset_image_path(d.db_root, d.db_images[size_t(db)]).string(), fo, mo);
      if (!pair.error.isEmpty()) missing.push_back(pair.error.toStdString());
      const bool ok = ev.positives.contains(q, db);
      ui::save_png(ui::draw_matches(pair, true,
                                    QString("query %1 and its top-1 (db %2, %3) by %4")
                                        .arg(q)
                                        .arg(db)
                                        .arg(ok ? "right" : "wrong")
                                        .arg(md.front().label)),
                   std::filesystem::path(a.out) / name);
    } else {
      auto fig = ui::make_matches_figure(md.front(), run, queries[i], int(k), &missing);
      ui::export_png(*fig, std::filesystem::path(a.out) / name, a.dpi);
    }
    written.emplace_back(name);
  }
  bar.finish();
  folder.commit(written);
  std::cout << queries.size() << " images of " << shown(method)
            << (a.local_features ? std::string("'s top-1 with its local-feature matches")
                                 : "'s top-" + std::to_string(k))
            << " -> " << shown(a.out) << "\n";
  if (!missing.empty())
    std::cout << "missing images: " << missing.size() << " (placeholders drawn), e.g. "
              << shown(missing.front()) << "\n";
  return 0;
}

// Refuses an option the mode does not use: an option given in vain is an
// error, not silence.
void check_options_apply(const ExportArgs& a) {
  const std::vector<std::string> derived = {"derived",   "derived-from", "sue-k",
                                            "sue-slope", "sue-cap",      "sue-squared"};
  struct Use {
    const char* option;
    std::vector<std::string> modes;
  };
  std::vector<Use> uses = {{"format", {"predictions"}}, {"k", {"predictions", "pairs"}},
                           {"only-wrong", {"pairs"}},   {"most-uncertain", {"pairs"}},
                           {"dpi", {"pairs"}},          {"local-features", {"pairs"}},
                           {"platform", {"pairs"}},     {"force", {"descriptors", "pairs"}}};
  for (const auto& d : derived) uses.push_back({d.c_str(), {"predictions", "pairs"}});
  for (const Use& u : uses) {
    if (!a.has(u.option)) continue;
    if (std::find(u.modes.begin(), u.modes.end(), a.what) != u.modes.end()) continue;
    std::string modes;
    for (const auto& m : u.modes) modes += (modes.empty() ? "" : " and ") + m;
    throw StunError("stun export " + a.what + ": --" + u.option + " does not apply (it is for " +
                    modes + ")");
  }
}

int run_export(const ExportArgs& a) {
  check_options_apply(a);
  RunFile run = read_run_file(a.run);
  if (run.methods.empty()) throw StunError(a.run + ": the run holds no methods");
  const std::string method = a.has("method") ? a.method : run.methods.front().name;
  if (a.what == "descriptors") {
    for (const auto& f : export_descriptors(run, method, a.out, a.run, a.force))
      std::cout << shown(f.string()) << "\n";
    return 0;
  }
  add_derived(run, derived_options(*a.cmd, a.derived), std::cerr);
  if (a.what == "pairs") return export_pairs(run, method, a);
  const PredictionFormat format = parse_prediction_format(a.format);
  const MethodRecord* m = run.find_method(method);
  const std::vector<double> u = m ? query_uncertainty(*m) : std::vector<double>();
  export_predictions(run, method, u, format, a.k, a.out);
  std::cout << a.out << "\n";
  return 0;
}

}  // namespace

Run define_export(CLI::App& cmd) {
  describe(
      cmd,
      "descriptors: DIR/database_descriptors.npy and queries_descriptors.npy (the names of\n"
      "VPR-methods-evaluation), the variances (database_variances.npy, queries_variances.npy)\n"
      "when the method has them, and database_utm.npy / queries_utm.npy.\n"
      "predictions: per query its top-k matches: csv (query, uncertainty, then per rank the\n"
      "database image, distance, metres and correct flag), txt (the query's image path and\n"
      "the predicted paths on one line) or msls (the MSLS submission file: the query key and\n"
      "the predicted keys). pairs: one PNG per query (DIR/q<index>.png), the query beside\n"
      "its top-k matches with the paper's borders (purple query, green correct, red wrong);\n"
      "the evaluated queries, only the wrong ones, or the N most uncertain. A derived method\n"
      "(teacher:sue) exports its base's ranking with its own uncertainty.");
  auto a = std::make_shared<ExportArgs>();
  a->cmd = &cmd;
  CliOptions o(cmd);
  o.positional("WHAT", a->what, "what to export: descriptors, predictions or pairs", true,
               {"descriptors", "predictions", "pairs"});
  o.positional("RUN", a->run, "the run file (.h5)");
  o.text(OptionDoc("method", "M", "the method"), a->method);
  cmd.get_option("--method")->default_str("the run's first");
  o.text(OptionDoc("out", "PATH", "output folder (descriptors, pairs) or file (predictions)")
             .must_be_given(),
         a->out);
  o.text(OptionDoc("format", "F", "predictions: csv, txt or msls", {"csv", "txt", "msls"}),
         a->format);
  o.integer(OptionDoc("k", "K", "matches per query").at_least(1), a->k);
  cmd.get_option("--k")->default_str("predictions: all stored; pairs: 5");
  o.flag(OptionDoc("only-wrong", "", "pairs: only queries whose top-1 is wrong"), a->only_wrong);
  o.integer(
      OptionDoc("most-uncertain", "N", "pairs: the N most uncertain queries (needs an uncertainty)")
          .at_least(0),
      a->most_uncertain);
  o.real(OptionDoc("dpi", "D", "pairs: PNG resolution").in_range(10, 1200), a->dpi);
  o.text(OptionDoc("queries", "LIST", "pairs: these query indices (comma separated)"), a->queries);
  o.flag(OptionDoc("local-features", "",
                   "pairs: the query and its top-1 with their local-feature matches (the fit's "
                   "inliers as lines, the rest faint; the run's verification settings), as the "
                   "GUI's Matches window"),
         a->local_features);
  o.flag(OptionDoc("force", "",
                   "descriptors, pairs: replace what DIR holds of another command's output, or "
                   "files of these names that stun has no record of writing (an export replaces "
                   "its own previous export whole without it)"),
         a->force);
  o.text(OptionDoc("platform", "NAME", "pairs: Qt platform"), a->platform);
  cmd.get_option("--platform")->default_str("offscreen without a display");
  describe_derived_args(a->derived, o, "every method without a variance of its own");
  return [a] { return run_export(*a); };
}

}  // namespace stun::cli
