// stun: subcommands. Thin: parsing (app/cli.h, CLI11) and dispatch only. Built twice
// (app/full_binary.h): as `stun`, without LibTorch and Qt, which runs the
// light commands itself and hands the others to `stun-full`; and, with
// STUN_FULL_BINARY defined, as `stun-full`, which runs every command.

#include <algorithm>
#include <cstdlib>
#include <iostream>
#include <new>
#include <string>
#include <vector>

#include "app/address_limit.h"
#include "app/cli.h"
#include "app/commands.h"
#include "app/full_binary.h"
#include "app/terminal.h"
#include "core/io/place_dataset.h"
#include "core/util/error.h"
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
    {"export", STUN_FULL_COMMAND(define_export),
     "a run's descriptors (.npy) or predictions (csv, txt, msls) for other VPR tools"},
    {"report", STUN_FULL_COMMAND(define_report), "all figures and tables for a run file, headless"},
    {"gui", STUN_FULL_COMMAND(define_gui), "the desktop application (the default with no command)"},
    {"info", stun::cli::define_info, "describe a structure .mat, run file, .npy or dataset folder"},
    {"bench", stun::cli::define_bench, "time kNN + every metric against a plain matrix product"},
    {"experiment", STUN_FULL_COMMAND(define_experiment),
     "table1: train every method, one run file, Table I + nuisance analysis"},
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

int run(int argc, char** argv) {
  stun::cli::GlobalOptions globals;
  auto root = stun::cli::make_root(globals, STUN_VERSION);
  std::vector<std::pair<CLI::App*, stun::cli::Run>> runs;
  std::vector<CLI::App*> full_commands;  // run in stun-full
  for (const auto& c : kCommands) {
    CLI::App* cmd = root->add_subcommand(c.name, c.summary);
    if (c.define) {
      runs.emplace_back(cmd, c.define(*cmd));
    } else {
      // stun-full parses it: take everything as it is, --help included.
      cmd->prefix_command();
      cmd->allow_extras();
      cmd->set_help_flag();
      cmd->fallthrough(false);  // --help and the global options after it are stun-full's too
      full_commands.push_back(cmd);
      const std::string what = std::string("stun ") + c.name;
      runs.emplace_back(cmd, [what]() -> int { stun::cli::run_in_full_binary(what); });
    }
  }
  try {
    root->parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << root->help();
    return 0;
  } catch (const CLI::CallForVersion& e) {
    std::cout << e.what() << "\n";
    return 0;
  } catch (const CLI::ParseError& e) {
    const std::string cmd = command_of(*root);
    const auto rest = root->remaining();
    if (cmd == "stun" && !rest.empty() && rest.front().rfind('-', 0) != 0)
      throw stun::StunError("unknown command '" + rest.front() + "' (see 'stun --help')");
    throw stun::StunError(cmd + ": " + e.what() + " (see '" + cmd + " --help')");
  }
  // STUN_CHECK_COMMAND_LINE=1: parse and check the command line, run
  // nothing (tests/app/readme_commands.py runs the documented commands so).
  if (const char* check = std::getenv("STUN_CHECK_COMMAND_LINE"); check && *check == '1') {
    std::cout << command_of(*root) << ": the command line is valid\n";
    return 0;
  }
  bool full = true;  // no command: the GUI
  for (auto& [cmd, go] : runs)
    if (cmd->parsed())
      full = std::find(full_commands.begin(), full_commands.end(), cmd) != full_commands.end();
  apply_globals(globals, full);
  for (auto& [cmd, go] : runs)
    if (cmd->parsed()) return go();
  // No command: the GUI when there is a display to show it on.
  if (stun::cli::display_available()) {
#ifdef STUN_FULL_BINARY
    for (auto& [cmd, go] : runs)
      if (cmd->get_name() == "gui") return go();
#else
    stun::cli::run_in_full_binary("the desktop application");
#endif
  }
  std::cout << root->help();
  return 0;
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
