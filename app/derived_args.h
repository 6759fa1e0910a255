#pragma once
// The derived-uncertainty options shared by stun eval, report, gui and
// experiment (--derived, --derived-from, --sue-k, --sue-slope, --sue-cap).

#include <iosfwd>
#include <string>
#include <vector>

#include "app/args.h"
#include "core/jobs/derived_methods.h"

namespace stun::cli {

// The option specs, to append to a command's options. `bases_default`
// describes the default of --derived-from in the help.
std::vector<OptionSpec> derived_option_specs(const std::string& bases_default);

// The options given; `default_bases` (when not empty) replaces "every
// method without a variance" as the default of --derived-from.
DerivedOptions derived_options(const Args& a, const std::vector<std::string>& default_bases = {});

// Adds the derived methods to `run` and prints each note to `out`.
void add_derived(RunFile& run, const DerivedOptions& opt, std::ostream& out);

}  // namespace stun::cli
