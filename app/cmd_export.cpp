// stun export: a run's method in the files other VPR tools read.

#include <QApplication>

#include <cstdio>
#include <filesystem>
#include <iostream>

#include "app/args.h"
#include "app/commands.h"
#include "app/derived_args.h"
#include "app/qt_app.h"
#include "app/terminal.h"
#include "core/io/run_file.h"
#include "core/jobs/derived_methods.h"
#include "core/jobs/evaluate_run.h"
#include "core/jobs/export.h"
#include "core/util/error.h"
#include "ui/charts/export.h"
#include "ui/charts/gallery.h"
#include "ui/charts/method_data.h"

namespace stun::cli {
namespace {

int export_pairs(const RunFile& run, const std::string& method, const Args& a,
                 const std::string& out) {
  if (!run.find_method(method)) {
    std::string known;
    for (const auto& k : run.methods) known += (known.empty() ? "" : ", ") + k.name;
    throw StunError("no method '" + method + "' in the run (it has: " + known + ")");
  }
  const int64_t k = a.get_int("k", 5), most = a.get_int("most-uncertain", 0);
  if (k < 1 || k > 50) throw StunError("--k must be between 1 and 50, got " + std::to_string(k));
  if (most < 0) throw StunError("--most-uncertain must be >= 0");
  const double dpi = a.get_double("dpi", 150.0);
  if (!(dpi >= 10 && dpi <= 1200)) throw StunError("--dpi must be between 10 and 1200");
  EvaluateRunOptions eo;
  eo.methods = {method};
  const EvaluatedRun ev = evaluate_run(run, eo);
  const std::vector<ui::MethodData> md = ui::method_data(run, ev);
  if (most > 0 && !md.front().eval->has_uncertainty)
    throw StunError("--most-uncertain: method '" + method + "' has no uncertainty");
  const std::vector<int64_t> queries = ui::queries_to_export(md.front(), a.has("only-wrong"), most);
  auto app = make_application(a.get_or("platform", ""));
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec) throw StunError(out + ": cannot create folder: " + ec.message());
  TerminalProgress bar;
  ui::MissingImages missing;
  for (size_t i = 0; i < queries.size(); ++i) {
    bar.context().report("pairs", double(i), double(queries.size()));
    auto fig = ui::make_matches_figure(md.front(), run, queries[i], int(k), &missing);
    char name[32];
    std::snprintf(name, sizeof name, "q%06lld.png", (long long)queries[i]);
    ui::export_png(*fig, std::filesystem::path(out) / name, dpi);
  }
  bar.finish();
  std::cout << queries.size() << " images of " << method << "'s top-" << k << " -> " << out << "\n";
  if (!missing.empty())
    std::cout << "missing images: " << missing.size() << " (placeholders drawn), e.g. "
              << missing.front() << "\n";
  return 0;
}

}  // namespace

int cmd_export(const Argv& argv) {
  Args a("export",
         "stun export descriptors RUN.h5 --method M --out DIR\n"
         "       stun export predictions RUN.h5 --method M --format csv|txt|msls --out FILE "
         "[--k K]\n"
         "       stun export pairs RUN.h5 --method M --out DIR [--k 5] [--only-wrong] "
         "[--most-uncertain N]",
         "descriptors: DIR/database_descriptors.npy and queries_descriptors.npy (the names of\n"
         "VPR-methods-evaluation), the variances (database_variances.npy, queries_variances.npy)\n"
         "when the method has them, and database_utm.npy / queries_utm.npy.\n"
         "predictions: per query its top-k matches: csv (query, uncertainty, then per rank the\n"
         "database image, distance, metres and correct flag), txt (the query's image path and\n"
         "the predicted paths on one line) or msls (the MSLS submission file: the query key and\n"
         "the predicted keys). pairs: one PNG per query (DIR/q<index>.png), the query beside\n"
         "its top-k matches with the paper's borders (purple query, green correct, red wrong);\n"
         "the evaluated queries, only the wrong ones, or the N most uncertain. A derived method\n"
         "(teacher:sue) exports its base's ranking with its own uncertainty.",
         {{"method", "M", "the method (default: the run's first)"},
          {"out", "PATH", "output folder (descriptors) or file (predictions)"},
          {"format", "F", "predictions: csv (default), txt or msls"},
          {"k", "K", "matches per query (predictions default: all stored; pairs: 5)"},
          {"only-wrong", "", "pairs: only queries whose top-1 is wrong"},
          {"most-uncertain", "N", "pairs: the N most uncertain queries (needs an uncertainty)"},
          {"dpi", "D", "pairs: PNG resolution (default 150)"},
          {"platform", "NAME", "pairs: Qt platform (default: offscreen without a display)"}});
  for (OptionSpec& o : derived_option_specs("every method without a variance of its own"))
    a.add_option(std::move(o));
  if (!a.parse(argv)) return 0;
  const auto& pos = a.positionals();
  if (pos.size() != 2 || (pos[0] != "descriptors" && pos[0] != "predictions" && pos[0] != "pairs"))
    throw StunError(
        "stun export: give what to export and the run file: 'stun export "
        "descriptors|predictions|pairs RUN.h5 ...'");
  const auto out = a.get("out");
  if (!out) throw StunError("stun export " + pos[0] + ": --out is required");
  RunFile run = read_run_file(pos[1]);
  if (run.methods.empty()) throw StunError(pos[1] + ": the run holds no methods");
  const std::string method = a.get_or("method", run.methods.front().name);
  if (pos[0] == "descriptors") {
    for (const auto& f : export_descriptors(run, method, *out)) std::cout << f.string() << "\n";
    return 0;
  }
  add_derived(run, derived_options(a), std::cerr);
  if (pos[0] == "pairs") return export_pairs(run, method, a, *out);
  const PredictionFormat format = parse_prediction_format(a.get_or("format", "csv"));
  const MethodRecord* m = run.find_method(method);
  const std::vector<double> u = m ? query_uncertainty(*m) : std::vector<double>();
  export_predictions(run, method, u, format, a.get_int("k", 0), *out);
  std::cout << *out << "\n";
  return 0;
}

}  // namespace stun::cli
