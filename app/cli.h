#pragma once
// The command line on CLI11: one root `stun` with the global options, one
// subcommand per command. A command declares its options once, each bound
// to a typed field (its default), through CliOptions (an OptionSink, so the
// options the request structs describe, core/util/options.h, bind the same
// way); the help, the required checks, the choices and the ranges all come
// from that declaration.

#include <CLI/CLI.hpp>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "core/util/options.h"

namespace stun::cli {

// What a command does once its options are parsed: the exit code.
using Run = std::function<int()>;

// Declares a command's options on `cmd` (bound to state the returned Run
// owns) and returns what runs it.
using Define = Run (*)(CLI::App& cmd);

// Binds described options to a CLI11 command. A number's range and a
// text's choices become checks that name the option; a required option is
// required; the field's value is the default shown in the help.
class CliOptions : public OptionSink {
 public:
  explicit CliOptions(CLI::App& cmd) : cmd_(&cmd) {}
  void text(const OptionDoc& doc, std::string& field) override;
  void path(const OptionDoc& doc, std::filesystem::path& field) override;
  void integer(const OptionDoc& doc, int64_t& field) override;
  void integer(const OptionDoc& doc, int& field) override;
  void real(const OptionDoc& doc, double& field) override;
  void flag(const OptionDoc& doc, bool& field) override;
  void texts(const OptionDoc& doc, std::vector<std::string>& field) override;
  // A positional argument (NAME in the usage line), one of `choices` when
  // they are given.
  void positional(const std::string& name, std::string& field, const std::string& help,
                  bool required = true, const std::vector<std::string>& choices = {});
  void positionals(const std::string& name, std::vector<std::string>& field,
                   const std::string& help);

 private:
  // `numeric`: the value must be a plain decimal number (`integral`: an
  // integer), finite and within the doc's range.
  CLI::Option* finish(CLI::Option* o, const OptionDoc& doc, const std::string& default_text,
                      const char* kind, bool integral = false, bool numeric = false);
  CLI::App* cmd_;
};

// Every command's options as JSON, one object per line: {"command", "option"
// ("--bins" or a positional's NAME), "kind" (text, path, integer, real,
// flag, texts, positional), "min", "max", "choices", "required"}. Printed
// with STUN_LIST_OPTIONS=1: the fuzz suite's option cases are generated from
// it (tests/fuzz/option_cases.py).
std::string list_options(const CLI::App& root);

// An option as the help shows it: its label ("--bins N", or a positional's
// NAME) and its text with "(required)" or "(default: ...)". The man page
// (app/man_page.h) uses the same.
std::string option_label(const CLI::Option* o);
std::string option_help(const CLI::Option* o);
// "stun eval [options] [RUN]": the command, its required options, then its
// positionals.
std::string usage_line(const CLI::App& cmd);
// A command's own options apart from --help, split into its positionals
// and its named options, in declaration order (the help and the man page).
struct CommandOptions {
  std::vector<const CLI::Option*> positionals, options;
};
CommandOptions command_options(const CLI::App& cmd);
// The root's options every command accepts (--threads, --device, ...), not
// --help and --version.
std::vector<const CLI::Option*> global_options(const CLI::App& root);

// Whether option `name` (without dashes) was given on `cmd`'s command line.
bool given(const CLI::App& cmd, const std::string& name);

// The global options, parsed once by the root before or after the command.
struct GlobalOptions {
  int threads = 0;              // 0: all cores
  std::string device = "auto";  // auto | cpu | cuda
  bool allow_outside_root = false;
};

// The root command: STUN Studio's description, --version, the global
// options (which every command also accepts after its name) and the help
// format every command shares.
std::unique_ptr<CLI::App> make_root(GlobalOptions& globals, const std::string& version);

// A command's long description (shown by `stun CMD --help` under its usage
// line; the one-line summary is the root's list).
void describe(CLI::App& cmd, const std::string& text);

// Parses "1,5,10" into positive integers; throws StunError naming the option.
std::vector<int> parse_int_list(const std::string& text, const std::string& option);

// "a,b,,c" -> {"a", "b", "c"}: a comma-separated list option (--methods).
std::vector<std::string> split_list(const std::string& s);

}  // namespace stun::cli
