#include "app/derived_args.h"

#include <ostream>

#include "core/util/text.h"

namespace stun::cli {

void describe_derived_args(DerivedArgs& args, OptionSink& sink, const std::string& bases_default) {
  using Doc = OptionDoc;
  sink.text(Doc("derived", "KINDS",
                "training-free uncertainties of each base method's ranking, evaluated as methods "
                "'<base>:<kind>': l2 (top-1 distance), pa (d1/d2), sue (spatial spread of the "
                "top-k), a list, all or none"),
            args.kinds);
  sink.text(
      Doc("derived-from", "LIST", "base methods for --derived (default: " + bases_default + ")"),
      args.bases);
  sink.integer(Doc("sue-k", "K", "neighbours of SUE").in_range(1, 1000), args.sue.k);
  sink.real(
      Doc("sue-slope", "S", "slope of SUE's weights exp(-S d) on L2 distances").in_range(0, 1e6),
      args.sue.slope);
  sink.real(
      Doc("sue-cap", "M", "SUE's cap on each signed offset in metres, 0 for none").in_range(0, 1e9),
      args.sue.cap_m);
  sink.flag(Doc("sue-squared", "",
                "SUE's weights on squared distances, as SUE's released script computes on STUN's "
                "result pickle (faiss squared L2)"),
            args.sue.squared);
}

DerivedOptions derived_options(const CLI::App& cmd, const DerivedArgs& args,
                               const std::vector<std::string>& default_bases) {
  DerivedOptions o;
  o.kinds = parse_derived_kinds(args.kinds);
  if (given(cmd, "derived-from")) {
    o.explicit_bases = true;
    if (args.bases != "none") o.bases = split_list(args.bases);
  } else if (!default_bases.empty()) {
    o.bases = default_bases;
  }
  o.sue = args.sue;
  return o;
}

void add_derived(RunFile& run, const DerivedOptions& opt, std::ostream& out) {
  for (const std::string& n : add_derived_methods(run, opt)) out << "note: " << shown(n) << "\n";
}

}  // namespace stun::cli
