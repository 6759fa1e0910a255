#pragma once
// A small command-line parser: declared options with help text, `--name
// value` or `--name=value`, flags, repeatable options and positionals.

#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace stun::cli {

struct OptionSpec {
  std::string name;   // without dashes: "db-mu"
  std::string value;  // placeholder shown in help ("FILE"); empty for a flag
  std::string help;
  bool repeatable = false;
};

class Args {
 public:
  Args(std::string command, std::string usage, std::string summary,
       std::vector<OptionSpec> options);

  // Parses argv after the command name. Throws StunError on an unknown
  // option or a missing value. Returns false when --help was given (help is
  // then printed to stdout).
  bool parse(const std::vector<std::string>& argv);
  // Declares one more option (before parse).
  void add_option(OptionSpec spec) { options_.push_back(std::move(spec)); }

  bool has(const std::string& name) const;
  std::optional<std::string> get(const std::string& name) const;
  std::vector<std::string> get_all(const std::string& name) const;
  std::string get_or(const std::string& name, const std::string& fallback) const;
  double get_double(const std::string& name, double fallback) const;
  int64_t get_int(const std::string& name, int64_t fallback) const;
  const std::vector<std::string>& positionals() const { return positionals_; }

  std::string help() const;

 private:
  const OptionSpec* find(const std::string& name) const;
  std::string command_, usage_, summary_;
  std::vector<OptionSpec> options_;
  std::map<std::string, std::vector<std::string>> values_;
  std::vector<std::string> positionals_;
};

// Parses "1,5,10" into integers; throws StunError naming the option.
std::vector<int> parse_int_list(const std::string& text, const std::string& option);

// "a,b,,c" -> {"a", "b", "c"}: a comma-separated list option (--methods).
std::vector<std::string> split_list(const std::string& s);

}  // namespace stun::cli
