#include "app/derived_args.h"

#include <ostream>

#include "core/util/error.h"

namespace stun::cli {

std::vector<OptionSpec> derived_option_specs(const std::string& bases_default) {
  return {
      {"derived", "KINDS",
       "training-free uncertainties of each base method's ranking, evaluated as methods "
       "'<base>:<kind>': l2 (top-1 distance), pa (d1/d2), sue (spatial spread of the top-k), "
       "a list, all or none (default: l2,pa,sue)"},
      {"derived-from", "LIST", "base methods for --derived (default: " + bases_default + ")"},
      {"sue-k", "K", "neighbours of SUE (default: 10)"},
      {"sue-slope", "S", "slope of SUE's weights exp(-S d) on L2 distances (default: 350)"},
      {"sue-cap", "M", "SUE's cap on each signed offset in metres, 0 for none (default: 500)"},
      {"sue-squared", "",
       "SUE's weights on squared distances, as SUE's released script computes on STUN's "
       "result pickle (faiss squared L2)"},
  };
}

DerivedOptions derived_options(const Args& a, const std::vector<std::string>& default_bases) {
  DerivedOptions o;
  if (auto v = a.get("derived")) o.kinds = parse_derived_kinds(*v);
  if (auto v = a.get("derived-from")) {
    o.explicit_bases = true;
    if (*v != "none") o.bases = split_list(*v);
  } else if (!default_bases.empty()) {
    o.bases = default_bases;
  }
  o.sue.k = a.get_int("sue-k", 10);
  if (o.sue.k < 1 || o.sue.k > 1000)
    throw StunError("--sue-k must be between 1 and 1000, got " + std::to_string(o.sue.k));
  o.sue.slope = a.get_double("sue-slope", 350.0);
  if (!(o.sue.slope >= 0.0 && o.sue.slope <= 1e6))
    throw StunError("--sue-slope must be between 0 and 1e6, got " + a.get_or("sue-slope", ""));
  o.sue.squared = a.has("sue-squared");
  o.sue.cap_m = a.get_double("sue-cap", 500.0);
  if (!(o.sue.cap_m >= 0.0 && o.sue.cap_m <= 1e9))
    throw StunError("--sue-cap must be >= 0 metres, got " + a.get_or("sue-cap", ""));
  return o;
}

void add_derived(RunFile& run, const DerivedOptions& opt, std::ostream& out) {
  for (const std::string& n : add_derived_methods(run, opt)) out << "note: " << n << "\n";
}

}  // namespace stun::cli
