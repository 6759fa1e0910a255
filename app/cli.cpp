#include "app/cli.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <regex>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/util/error.h"

namespace stun::cli {

namespace {

// What each declared option is, for list_options: CLI11 keeps the name and
// the checks, not the kind and the range they came from.
struct Declared {
  std::string kind;
  OptionDoc doc;
};
std::vector<std::pair<const CLI::Option*, Declared>>& declared() {
  static std::vector<std::pair<const CLI::Option*, Declared>> all;
  return all;
}

std::string join(const std::vector<std::string>& items, const std::string& sep) {
  std::string out;
  for (const auto& s : items) out += (out.empty() ? "" : sep) + s;
  return out;
}

// Whether `v` is written as a plain decimal number: an optional sign, digits
// with at most one point and an exponent (none of those for an integer).
// Refuses what strtod would also read: hex (0x10), nan, inf, spaces.
bool plain_number(const std::string& v, bool integral) {
  static const std::regex integer("[+-]?[0-9]+");
  static const std::regex real("[+-]?([0-9]+\\.?[0-9]*|\\.[0-9]+)([eE][+-]?[0-9]+)?");
  return std::regex_match(v, integral ? integer : real);
}

// A number's check: the whole value is a plain decimal number (an integer
// for an integer field), finite, within the option's range if it has one.
CLI::Validator range_check(const OptionDoc& doc, bool integral) {
  const std::optional<double> lo = doc.min, hi = doc.max;
  auto bound = [](double v) {
    std::ostringstream out;
    out << v;
    return out.str();
  };
  std::string what = integral ? "an integer" : "a number";
  if (lo && hi) {
    what += " from " + bound(*lo) + " to " + bound(*hi);
  } else if (lo) {
    what += " at least " + bound(*lo);
  } else if (hi) {
    what += " at most " + bound(*hi);
  }
  return CLI::Validator(
      [lo, hi, what, integral](std::string& value) -> std::string {
        std::string refused = "expects " + what + ", got '" + value + "'";
        if (!plain_number(value, integral)) return refused;
        double v = 0;
        try {
          size_t used = 0;
          v = integral ? double(std::stoll(value, &used)) : std::stod(value, &used);
          if (used != value.size()) return refused;
        } catch (const std::exception&) {
          return refused;
        }
        if (!std::isfinite(v) || (lo && v < *lo) || (hi && v > *hi)) return refused;
        return std::string();
      },
      "", "range");
}

CLI::Validator choice_check(const std::vector<std::string>& choices) {
  return CLI::Validator(
      [choices](std::string& value) -> std::string {
        if (std::find(choices.begin(), choices.end(), value) != choices.end()) return std::string();
        return "expects one of " + join(choices, ", ") + ", got '" + value + "'";
      },
      "", "choices");
}

// Wraps `text` to `width` columns, every line after the first indented by `indent`.
std::string wrap(const std::string& text, size_t indent, size_t width) {
  std::istringstream words(text);
  std::string word, out, line;
  while (words >> word) {
    if (!line.empty() && indent + line.size() + 1 + word.size() > width) {
      out += line + "\n" + std::string(indent, ' ');
      line.clear();
    }
    line += (line.empty() ? "" : " ") + word;
  }
  return out + line;
}

using Line = std::pair<std::string, std::string>;  // label, help

void print_lines(std::ostream& out, const std::vector<Line>& lines) {
  size_t width = 0;
  for (const auto& l : lines) width = std::max(width, l.first.size());
  width = std::min<size_t>(width, 28);
  for (const auto& [label, help] : lines) {
    out << "  " << label;
    if (label.size() > width) {
      out << "\n" << std::string(width + 4, ' ');
    } else {
      out << std::string(width + 2 - label.size(), ' ');
    }
    out << wrap(help, width + 4, 100) << "\n";
  }
}

std::vector<Line> lines_of(const std::vector<const CLI::Option*>& options) {
  std::vector<Line> lines;
  lines.reserve(options.size());
  for (const auto* o : options) lines.emplace_back(option_label(o), option_help(o));
  return lines;
}

// The help of `stun` and of every command, in one format: usage, the
// description, the options with their defaults, then the global options.
class Help : public CLI::Formatter {
 public:
  std::string make_help(const CLI::App* app, std::string /*name*/,
                        CLI::AppFormatMode /*mode*/) const override {
    std::ostringstream out;
    const CLI::App* root = app;
    while (root->get_parent() != nullptr) root = root->get_parent();
    const std::vector<const CLI::Option*> globals = global_options(*root);
    if (app == root) {
      out << app->get_description() << "\n\nusage: stun [global options] <command> [options]\n\n"
          << "commands:\n";
      for (const CLI::App* c : app->get_subcommands({})) {
        out << "  " << c->get_name()
            << std::string(c->get_name().size() < 15 ? 15 - c->get_name().size() : 1, ' ')
            << c->get_description() << "\n";
      }
      std::vector<Line> lines = lines_of(globals);
      lines.emplace_back("--help", "this help; 'stun <command> --help' for a command's options");
      lines.emplace_back("--version", "print the version");
      out << "\nglobal options (before or after the command):\n";
      print_lines(out, lines);
      return out.str();
    }
    const auto [positionals, options] = command_options(*app);
    out << wrap("usage: " + usage_line(*app), 4, 100) << "\n\n";
    if (!app->get_footer().empty()) out << app->get_footer() << "\n\n";
    if (!positionals.empty()) {
      out << "arguments:\n";
      print_lines(out, lines_of(positionals));
      out << "\n";
    }
    out << "options:\n";
    print_lines(out, lines_of(options));
    std::vector<Line> lines = lines_of(globals);
    lines.emplace_back("--help", "this help");
    out << "\nglobal options (before or after the command):\n";
    print_lines(out, lines);
    return out.str();
  }
};

}  // namespace

std::string option_label(const CLI::Option* o) {
  if (o->get_positional()) return o->get_name();
  std::string label = o->get_name(false, true);  // "--name"
  if (auto comma = label.find(','); comma != std::string::npos) label = label.substr(comma + 1);
  if (o->get_type_size() != 0 && !o->get_type_name().empty()) label += " " + o->get_type_name();
  return label;
}

std::string option_help(const CLI::Option* o) {
  std::string help = o->get_description();
  if (o->get_required() && !o->get_positional()) {
    help += " (required)";
  } else if (!o->get_default_str().empty()) {
    help += " (default: " + o->get_default_str() + ")";
  }
  return help;
}

std::string usage_line(const CLI::App& cmd) {
  std::string usage = "stun " + cmd.get_name();
  std::string positionals;
  for (const CLI::Option* o : cmd.get_options()) {
    if (o->get_positional()) {
      positionals += " " + (o->get_required() ? o->get_name() : "[" + o->get_name() + "]") +
                     (o->get_expected_max() > 1 ? "..." : "");
    } else if (o->get_required()) {
      usage += " " + option_label(o);
    }
  }
  return usage + " [options]" + positionals;
}

CommandOptions command_options(const CLI::App& cmd) {
  CommandOptions out;
  for (const CLI::Option* o : cmd.get_options()) {
    if (o->get_positional()) {
      out.positionals.push_back(o);
    } else if (o->get_name(false, true).find("--help") == std::string::npos) {
      out.options.push_back(o);
    }
  }
  return out;
}

std::vector<const CLI::Option*> global_options(const CLI::App& root) {
  std::vector<const CLI::Option*> out;
  for (const CLI::Option* o : root.get_options()) {
    const std::string n = o->get_name(false, true);
    if (n.find("--help") == std::string::npos && n.find("--version") == std::string::npos)
      out.push_back(o);
  }
  return out;
}

CLI::Option* CliOptions::finish(CLI::Option* o, const OptionDoc& doc,
                                const std::string& default_text, const char* kind, bool integral,
                                bool numeric) {
  declared().push_back({o, {kind, doc}});
  std::string help = doc.help;
  if (!doc.choices.empty() && help.find(doc.choices.front()) == std::string::npos)
    help += "; one of " + join(doc.choices, ", ");
  o->description(help);
  if (!doc.placeholder.empty()) o->type_name(doc.placeholder);
  if (!doc.choices.empty()) o->check(choice_check(doc.choices));
  if (doc.min || doc.max || numeric) o->check(range_check(doc, integral));
  if (doc.required) o->required();
  if (!doc.required && !default_text.empty()) o->default_str(default_text);
  return o;
}

void CliOptions::text(const OptionDoc& doc, std::string& field) {
  finish(cmd_->add_option("--" + doc.name, field), doc, field, "text");
}

void CliOptions::path(const OptionDoc& doc, std::filesystem::path& field) {
  auto* o = cmd_->add_option_function<std::string>("--" + doc.name,
                                                   [&field](const std::string& v) { field = v; });
  finish(o, doc, field.string(), "path");
}

// Integers in base 10 (CLI11 alone would read 010 as 8 and accept 0x10);
// the check has already refused anything else.
void CliOptions::integer(const OptionDoc& doc, int64_t& field) {
  auto* o = cmd_->add_option_function<std::string>(
      "--" + doc.name, [&field](const std::string& v) { field = std::stoll(v); });
  finish(o, doc, std::to_string(field), "integer", true, true);
}

void CliOptions::integer(const OptionDoc& doc, int& field) {
  OptionDoc d = doc;
  const double lo = std::numeric_limits<int>::min(), hi = std::numeric_limits<int>::max();
  d.min = std::max(d.min.value_or(lo), lo);
  d.max = std::min(d.max.value_or(hi), hi);
  auto* o = cmd_->add_option_function<std::string>(
      "--" + doc.name, [&field](const std::string& v) { field = int(std::stoll(v)); });
  finish(o, d, std::to_string(field), "integer", true, true);
}

void CliOptions::real(const OptionDoc& doc, double& field) {
  std::ostringstream text;
  text << field;
  finish(cmd_->add_option("--" + doc.name, field), doc, text.str(), "real", false, true);
}

void CliOptions::flag(const OptionDoc& doc, bool& field) {
  OptionDoc d = doc;
  d.placeholder.clear();
  finish(cmd_->add_flag("--" + doc.name, field), d, "", "flag");
}

void CliOptions::texts(const OptionDoc& doc, std::vector<std::string>& field) {
  // One value per occurrence: `--set a=1 --set b=2`.
  auto* o = cmd_->add_option("--" + doc.name, field)->allow_extra_args(false);
  finish(o, doc, join(field, ","), "texts");
}

void CliOptions::positional(const std::string& name, std::string& field, const std::string& help,
                            bool required, const std::vector<std::string>& choices) {
  auto* o = cmd_->add_option(name, field, help);
  if (required) o->required();
  if (!choices.empty()) o->check(choice_check(choices));
  OptionDoc doc(name, name, help, choices);
  doc.required = required;
  declared().push_back({o, {"positional", doc}});
}

void CliOptions::positionals(const std::string& name, std::vector<std::string>& field,
                             const std::string& help) {
  cmd_->add_option(name, field, help);
}

std::string list_options(const CLI::App& root) {
  std::string out;
  std::vector<const CLI::App*> apps{&root};
  for (const CLI::App* cmd : root.get_subcommands({})) apps.push_back(cmd);
  for (const CLI::App* cmd : apps) {
    for (const CLI::Option* o : cmd->get_options()) {
      const auto d = std::find_if(declared().begin(), declared().end(),
                                  [&](const auto& p) { return p.first == o; });
      if (d == declared().end()) continue;  // --help, --version
      const OptionDoc& doc = d->second.doc;
      nlohmann::ordered_json j;
      j["command"] = cmd == &root ? std::string() : cmd->get_name();  // "": a global option
      j["option"] = o->get_positional() ? doc.name : "--" + doc.name;
      j["kind"] = d->second.kind;
      j["min"] = doc.min ? nlohmann::ordered_json(*doc.min) : nlohmann::ordered_json();
      j["max"] = doc.max ? nlohmann::ordered_json(*doc.max) : nlohmann::ordered_json();
      j["choices"] = doc.choices;
      j["required"] = doc.required;
      out += j.dump() + "\n";
    }
  }
  return out;
}

bool given(const CLI::App& cmd, const std::string& name) {
  const CLI::Option* o = cmd.get_option_no_throw("--" + name);
  return o != nullptr && o->count() > 0;
}

std::unique_ptr<CLI::App> make_root(GlobalOptions& globals, const std::string& version) {
  auto root = std::make_unique<CLI::App>(
      "STUN Studio " + version +
          " - uncertainty-aware visual place recognition (STUN, self-teaching uncertainty)",
      "stun");
  root->formatter(std::make_shared<Help>());
  root->set_help_flag("-h,--help", "this help");
  root->set_version_flag("--version", "stun " + version);
  // Every command accepts the root's options after its name.
  root->fallthrough();
  root->require_subcommand(0, 1);
  CliOptions o(*root);
  o.integer(OptionDoc("threads", "N", "threads for BLAS, LibTorch and OpenMP").at_least(1),
            globals.threads);
  root->get_option("--threads")->default_str("all cores");
  o.text(OptionDoc("device", "D",
                   "where models train and embed: auto (CUDA when this LibTorch sees a GPU, "
                   "else the CPU), cpu or cuda",
                   {"auto", "cpu", "cuda"}),
         globals.device);
  o.flag(OptionDoc("allow-outside-root", "",
                   "read images whose names are absolute or leave their root folder with '..' "
                   "(refused by default)"),
         globals.allow_outside_root);
  return root;
}

void describe(CLI::App& cmd, const std::string& text) { cmd.footer(text); }

std::vector<int> parse_int_list(const std::string& text, const std::string& option) {
  std::vector<int> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      size_t used = 0;
      int v = std::stoi(item, &used);
      if (used != item.size() || v < 1) throw std::invalid_argument("");
      out.push_back(v);
    } catch (const std::exception&) {
      throw StunError("option '--" + option + "' expects positive integers like 1,5,10, got '" +
                      text + "'");
    }
  }
  if (out.empty()) throw StunError("option '--" + option + "' is empty");
  return out;
}

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start <= s.size()) {
    size_t comma = s.find(',', start);
    if (comma == std::string::npos) comma = s.size();
    if (comma > start) out.push_back(s.substr(start, comma - start));
    start = comma + 1;
  }
  return out;
}

}  // namespace stun::cli
