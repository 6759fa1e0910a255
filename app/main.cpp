// stun: subcommands. Thin: parsing (app/cli.h, CLI11) and dispatch only. Built twice
// (app/full_binary.h): as `stun`, without LibTorch and Qt, which runs the
// light commands itself and hands the others to `stun-full`; and, with
// STUN_FULL_BINARY defined, as `stun-full`, which runs every command.

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <memory>
#include <new>
#include <sstream>
#include <string>
#include <vector>

#include "app/address_limit.h"
#include "app/cli.h"
#include "app/commands.h"
#include "app/full_binary.h"
#include "app/man_page.h"
#include "app/terminal.h"
#include "core/io/place_dataset.h"
#include "core/util/error.h"
#include "core/util/json_text.h"
#include "core/util/text.h"
#include "core/util/threads.h"
#ifdef STUN_FULL_BINARY
#include "core/model/device_choice.h"
#endif

#ifndef STUN_VERSION
#define STUN_VERSION "0.0.0"
#endif

namespace {

struct Command {
  const char* name;
  stun::cli::Define define;  // null: the command runs in stun-full
  const char* summary;
};

// The commands that need LibTorch or Qt exist only in stun-full.
#ifdef STUN_FULL_BINARY
#define STUN_FULL_COMMAND(fn) stun::cli::fn
#else
#define STUN_FULL_COMMAND(fn) nullptr
#endif

const Command kCommands[] = {
    {"synth", STUN_FULL_COMMAND(define_synth),
     "generate the synthetic city benchmark (NetVLAD layout)"},
    {"train-teacher", STUN_FULL_COMMAND(define_train_teacher),
     "train a teacher (contrastive / triplet / quadruplet)"},
    {"train-student", STUN_FULL_COMMAND(define_train_student),
     "train the STUN student from a teacher"},
    {"train-baseline", STUN_FULL_COMMAND(define_train_baseline),
     "train a Table I baseline: mc-dropout, pfe or btl"},
    {"embed", STUN_FULL_COMMAND(define_embed),
     "embed a dataset split with one or more models into a run file"},
    {"eval", stun::cli::define_eval,
     "metrics from a run file, .npy descriptors or a STUN result pickle; --json"},
    {"import", stun::cli::define_import, "a peer's result file (stun-pickle) into a run file"},
    {"decide", stun::cli::define_decide,
     "accept thresholds per method with a guaranteed false discovery rate"},
    {"verify", STUN_FULL_COMMAND(define_verify),
     "geometric verification of a method's top-k with local features (SIFT, ORB)"},
    {"export", STUN_FULL_COMMAND(define_export),
     "a run's descriptors (.npy) or predictions (csv, txt, msls) for other VPR tools"},
    {"report", STUN_FULL_COMMAND(define_report), "all figures and tables for a run file, headless"},
    {"gui", STUN_FULL_COMMAND(define_gui), "the desktop application (the default with no command)"},
    {"info", stun::cli::define_info, "describe a structure .mat, run file, .npy or dataset folder"},
    {"bench", stun::cli::define_bench, "time kNN + every metric against a plain matrix product"},
    {"experiment", STUN_FULL_COMMAND(define_experiment),
     "table1 (every method of Table I over seeds) or ablation (the student's start, loss, epoch)"},
    {"demo", STUN_FULL_COMMAND(define_demo),
     "synthetic city -> teacher -> STUN student -> run file -> report"},
};

// The parsed command's name for messages ("stun eval"), or "stun".
std::string command_of(const CLI::App& root) {
  for (const CLI::App* c : root.get_subcommands()) return "stun " + c->get_name();
  return "stun";
}

// Applies the global options; `stun` checks --device's spelling only (the
// light commands run no model; stun-full checks "cuda" against its LibTorch).
// `full`: the command runs in stun-full. Under an address-space limit,
// `stun` fits the threads to it before the BLAS is loaded (app/address_limit.h).
void apply_globals(const stun::cli::GlobalOptions& g, bool full) {
#ifdef STUN_FULL_BINARY
  (void)full;
  stun::use_thread_count_in_torch();
  stun::set_thread_count(stun::cli::max_threads(g.threads));
  stun::set_device(g.device);
#else
  stun::set_thread_count(stun::cli::fit_threads_to_address_limit(full, g.threads));
#endif
  stun::set_allow_outside_root(g.allow_outside_root);
}

// An error message as the terminal shows it: control characters escaped,
// and each further line of a message of several indented, so no name in it
// can start a line of its own ("FAKE LINE: all good").
std::string error_text(const std::string& message) {
  std::string out;
  for (char c : stun::shown(message, stun::Newlines::Keep))
    out += c == '\n' ? "\n  " : std::string(1, c);
  return out;
}

// The command line: the root with the global options and every command,
// each bound to the state its Run owns.
struct CommandLine {
  stun::cli::GlobalOptions globals;
  std::unique_ptr<CLI::App> root;
  std::vector<std::pair<CLI::App*, stun::cli::Run>> runs;
  std::vector<CLI::App*> full_commands;  // run in stun-full
};

std::unique_ptr<CommandLine> make_command_line() {
  auto c = std::make_unique<CommandLine>();
  c->root = stun::cli::make_root(c->globals, STUN_VERSION);
  for (const auto& command : kCommands) {
    CLI::App* cmd = c->root->add_subcommand(command.name, command.summary);
    if (command.define) {
      c->runs.emplace_back(cmd, command.define(*cmd));
    } else {
      // stun-full parses it: take everything as it is, --help included.
      cmd->prefix_command();
      cmd->allow_extras();
      cmd->set_help_flag();
      cmd->fallthrough(false);  // --help and the global options after it are stun-full's too
      c->full_commands.push_back(cmd);
      const std::string what = std::string("stun ") + command.name;
      c->runs.emplace_back(cmd, [what]() -> int { stun::cli::run_in_full_binary(what); });
    }
  }
  // Listed with the commands; run() answers it before parsing.
  CLI::App* help = c->root->add_subcommand("help",
                                           "a command's help: 'stun help COMMAND' is "
                                           "'stun COMMAND --help'");
  help->prefix_command();
  help->allow_extras();
  return c;
}

// `stun help [COMMAND...]` as `stun [COMMAND...] --help`: the same text by
// construction; a COMMAND that is none is refused as on the command line.
// Returns the arguments to parse.
std::vector<const char*> help_as_option(const CommandLine& c, int argc, const char* const* argv) {
  std::vector<const char*> args(argv, argv + argc);
  if (argc >= 2 && std::string(argv[1]) == "help") {
    if (argc >= 3) {
      const auto commands = c.root->get_subcommands({});
      if (std::none_of(commands.begin(), commands.end(),
                       [&](const CLI::App* cmd) { return cmd->get_name() == argv[2]; }))
        throw stun::StunError("unknown command '" + std::string(argv[2]) + "' (see 'stun --help')");
    }
    args.erase(args.begin() + 1);
    args.push_back("--help");
  }
  return args;
}

// Parses argv; throws StunError with the message a user sees for a command
// line that does not parse. Returns false when --help or --version was
// answered (printed to `out`).
bool parse_command_line(CommandLine& c, int argc, const char* const* argv, std::ostream& out) {
  try {
    c.root->parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    out << c.root->help();
    return false;
  } catch (const CLI::CallForVersion& e) {
    out << e.what() << "\n";
    return false;
  } catch (const CLI::ParseError& e) {
    const std::string cmd = command_of(*c.root);
    const auto rest = c.root->remaining();
    if (cmd == "stun" && !rest.empty() && rest.front().rfind('-', 0) != 0)
      throw stun::StunError("unknown command '" + rest.front() + "' (see 'stun --help')");
    throw stun::StunError(cmd + ": " + e.what() + " (see '" + cmd + " --help')");
  }
  return true;
}

// STUN_CHECK_COMMAND_LINES=FILE: each line of FILE a JSON array of
// arguments (without the program's name); for each, a JSON line on stdout,
// {"ok": true} or {"ok": false, "message": the error as stun prints it}.
// Nothing runs. The fuzz suite's option cases (tests/fuzz/option_cases.py)
// check hundreds of command lines in one process so.
int check_command_lines(const char* file) {
  std::ifstream in(file);
  if (!in) throw stun::StunError(std::string(file) + ": cannot open the command lines");
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> args{"stun"};
    try {
      for (const auto& a : nlohmann::json::parse(line)) args.push_back(a.get<std::string>());
    } catch (const nlohmann::json::exception& e) {
      throw stun::StunError(std::string(file) + ": not a JSON array of strings: " + e.what());
    }
    std::vector<const char*> argv(args.size());
    std::transform(args.begin(), args.end(), argv.begin(),
                   [](const std::string& a) { return a.c_str(); });
    nlohmann::ordered_json result;
    try {
      auto c = make_command_line();
      std::ostringstream ignored;
      const std::vector<const char*> parsed = help_as_option(*c, int(argv.size()), argv.data());
      parse_command_line(*c, int(parsed.size()), parsed.data(), ignored);
      result["ok"] = true;
    } catch (const stun::StunError& e) {
      result["ok"] = false;
      result["message"] = "stun: error: " + error_text(e.what());
    }
    std::cout << stun::json_text(result) << "\n";
  }
  return 0;
}

int run(int argc, char** argv) {
  if (const char* file = std::getenv("STUN_CHECK_COMMAND_LINES")) return check_command_lines(file);
  auto line = make_command_line();
  CommandLine& c = *line;
  // STUN_LIST_OPTIONS=1: every command's options as JSON lines, nothing run.
  if (const char* list = std::getenv("STUN_LIST_OPTIONS"); list && *list == '1') {
    std::cout << stun::cli::list_options(*c.root);
    return 0;
  }
  // STUN_MAN_PAGE=1: the manual page stun(1) from the option definitions
  // (STUN_MAN_DATE for its date), nothing run.
  if (const char* man = std::getenv("STUN_MAN_PAGE"); man && *man == '1') {
#ifdef STUN_FULL_BINARY
    const char* date = std::getenv("STUN_MAN_DATE");
    std::cout << stun::cli::man_page(*c.root, STUN_VERSION, date ? date : "");
    return 0;
#else
    stun::cli::run_in_full_binary("the manual page");  // it holds every command's options
#endif
  }
  const std::vector<const char*> args = help_as_option(c, argc, argv);
  if (!parse_command_line(c, int(args.size()), args.data(), std::cout)) return 0;
  // STUN_CHECK_COMMAND_LINE=1: parse and check the command line, run
  // nothing (tests/app/readme_commands.py runs the documented commands so).
  if (const char* check = std::getenv("STUN_CHECK_COMMAND_LINE"); check && *check == '1') {
    std::cout << command_of(*c.root) << ": the command line is valid\n";
    return 0;
  }
  bool full = true;  // no command: the GUI
  for (auto& [cmd, go] : c.runs)
    if (cmd->parsed())
      full =
          std::find(c.full_commands.begin(), c.full_commands.end(), cmd) != c.full_commands.end();
  apply_globals(c.globals, full);
  for (auto& [cmd, go] : c.runs)
    if (cmd->parsed()) return go();
  // No command: the GUI when there is a display to show it on.
  if (stun::cli::display_available()) {
#ifdef STUN_FULL_BINARY
    for (auto& [cmd, go] : c.runs)
      if (cmd->get_name() == "gui") return go();
#else
    stun::cli::run_in_full_binary("the desktop application");
#endif
  }
  std::cout << c.root->help();
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // First: a stop signal from here on ends the job cleanly (app/terminal.h).
  stun::cli::install_interrupt_handler();
  stun::keep_freed_memory();
  stun::cli::remember_arguments(argc, argv);
  try {
    return run(argc, argv);
  } catch (const stun::Cancelled&) {
    const int sig = stun::cli::stop_signal();
    std::cerr << "stun: interrupted"
              << (sig ? std::string(" by ") + stun::cli::signal_name(sig) : "")
              << "; nothing half-written was left behind\n";
    return 128 + (sig ? sig : 2);
  } catch (const stun::StunError& e) {
    std::cerr << "stun: error: " << error_text(e.what()) << "\n";
    return 1;
  } catch (const std::bad_alloc&) {
    std::cerr << "stun: error: out of memory" << stun::cli::address_limit_note() << "\n";
    return 1;
  } catch (const std::exception& e) {
    // LibTorch's errors carry a backtrace after their first line.
    std::string what = e.what();
    what = what.substr(0, what.find('\n'));
    if (what.find("allocate memory") != std::string::npos) {
      std::cerr << "stun: error: out of memory (" << stun::shown(what) << ")"
                << stun::cli::address_limit_note() << "\n";
      return 1;
    }
    std::cerr << "stun: unexpected error: " << stun::shown(what) << "\n";
    return 2;
  }
}
