#pragma once
// The manual page stun(1), generated from the same option definitions as
// every command's --help (app/cli.h): `STUN_MAN_PAGE=1 stun-full` prints it,
// and the build writes it to man/stun.1.gz for `cmake --install`.

#include <CLI/CLI.hpp>
#include <string>

namespace stun::cli {

// The troff (man macros) page: NAME, SYNOPSIS, DESCRIPTION, the global
// options, one subsection per command of `root` (usage, description,
// arguments, options with defaults), exit status, environment, files and
// see-also. `date` goes in the title line (YYYY-MM-DD; may be empty).
std::string man_page(const CLI::App& root, const std::string& version, const std::string& date);

}  // namespace stun::cli
