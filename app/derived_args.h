#pragma once
// The derived-uncertainty options shared by stun eval, export, report, gui
// and experiment (--derived, --derived-from, --sue-k, --sue-slope, --sue-cap,
// --sue-squared).

#include <iosfwd>
#include <string>
#include <vector>

#include "app/cli.h"
#include "core/jobs/derived_methods.h"
#include "core/util/options.h"

namespace stun::cli {

// The options as parsed, each field its default.
struct DerivedArgs {
  std::string kinds = "l2,pa,sue";  // --derived
  std::string bases;                // --derived-from, when given
  SueOptions sue;                   // --sue-k, --sue-slope, --sue-cap, --sue-squared
};

// Declares the options on `sink`, bound to `args`. `bases_default`
// describes the default of --derived-from in the help.
void describe_derived_args(DerivedArgs& args, OptionSink& sink, const std::string& bases_default);

// The options given on `cmd` (where describe_derived_args declared them);
// `default_bases` (when not empty) replaces "every method without a
// variance" as the default of --derived-from.
DerivedOptions derived_options(const CLI::App& cmd, const DerivedArgs& args,
                               const std::vector<std::string>& default_bases = {});

// Adds the derived methods to `run` and prints each note to `out`.
void add_derived(RunFile& run, const DerivedOptions& opt, std::ostream& out);

}  // namespace stun::cli
