// stun export: a run's method in the files other VPR tools read.

#include <iostream>

#include "app/args.h"
#include "app/commands.h"
#include "app/derived_args.h"
#include "core/io/run_file.h"
#include "core/jobs/derived_methods.h"
#include "core/jobs/export.h"
#include "core/util/error.h"

namespace stun::cli {

int cmd_export(const Argv& argv) {
  Args a("export",
         "stun export descriptors RUN.h5 --method M --out DIR\n"
         "       stun export predictions RUN.h5 --method M --format csv|txt|msls --out FILE "
         "[--k K]",
         "descriptors: DIR/database_descriptors.npy and queries_descriptors.npy (the names of\n"
         "VPR-methods-evaluation), the variances (database_variances.npy, queries_variances.npy)\n"
         "when the method has them, and database_utm.npy / queries_utm.npy.\n"
         "predictions: per query its top-k matches: csv (query, uncertainty, then per rank the\n"
         "database image, distance, metres and correct flag), txt (the query's image path and\n"
         "the predicted paths on one line) or msls (the MSLS submission file: the query key and\n"
         "the predicted keys). A derived method (teacher:sue) exports its base's ranking with\n"
         "its own uncertainty.",
         {{"method", "M", "the method (default: the run's first)"},
          {"out", "PATH", "output folder (descriptors) or file (predictions)"},
          {"format", "F", "predictions: csv (default), txt or msls"},
          {"k", "K", "predictions: matches per query (default: all stored)"}});
  for (OptionSpec& o : derived_option_specs("every method without a variance of its own"))
    a.add_option(std::move(o));
  if (!a.parse(argv)) return 0;
  const auto& pos = a.positionals();
  if (pos.size() != 2 || (pos[0] != "descriptors" && pos[0] != "predictions"))
    throw StunError(
        "stun export: give what to export and the run file: 'stun export descriptors RUN.h5 "
        "...' or 'stun export predictions RUN.h5 ...'");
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
  const PredictionFormat format = parse_prediction_format(a.get_or("format", "csv"));
  const MethodRecord* m = run.find_method(method);
  const std::vector<double> u = m ? query_uncertainty(*m) : std::vector<double>();
  export_predictions(run, method, u, format, a.get_int("k", 0), *out);
  std::cout << *out << "\n";
  return 0;
}

}  // namespace stun::cli
