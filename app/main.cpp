// stun: subcommands. Thin: parsing and dispatch only. Built twice
// (app/full_binary.h): as `stun`, without LibTorch and Qt, which runs the
// light commands itself and hands the others to `stun-full`; and, with
// STUN_FULL_BINARY defined, as `stun-full`, which runs every command.

#include <cstring>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "app/commands.h"
#include "app/full_binary.h"
#include "app/terminal.h"
#include "core/io/place_dataset.h"
#include "core/util/error.h"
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
  int (*run)(const stun::cli::Argv&);  // null: the command runs in stun-full
  const char* summary;
};

// The commands that need LibTorch or Qt exist only in stun-full.
#ifdef STUN_FULL_BINARY
#define STUN_FULL_COMMAND(fn) stun::cli::fn
#else
#define STUN_FULL_COMMAND(fn) nullptr
#endif

const Command kCommands[] = {
    {"synth", STUN_FULL_COMMAND(cmd_synth),
     "generate the synthetic city benchmark (NetVLAD layout)"},
    {"train-teacher", STUN_FULL_COMMAND(cmd_train_teacher),
     "train a teacher (contrastive / triplet / quadruplet)"},
    {"train-student", STUN_FULL_COMMAND(cmd_train_student),
     "train the STUN student from a teacher"},
    {"train-baseline", STUN_FULL_COMMAND(cmd_train_baseline),
     "train a Table I baseline: mc-dropout, pfe or btl"},
    {"embed", STUN_FULL_COMMAND(cmd_embed),
     "embed a dataset split with one or more models into a run file"},
    {"eval", stun::cli::cmd_eval,
     "metrics from a run file, .npy descriptors or a STUN result pickle; --json"},
    {"import", stun::cli::cmd_import, "a peer's result file (stun-pickle) into a run file"},
    {"export", STUN_FULL_COMMAND(cmd_export),
     "a run's descriptors (.npy) or predictions (csv, txt, msls) for other VPR tools"},
    {"report", STUN_FULL_COMMAND(cmd_report), "all figures and tables for a run file, headless"},
    {"gui", STUN_FULL_COMMAND(cmd_gui), "the desktop application (the default with no command)"},
    {"info", stun::cli::cmd_info, "describe a structure .mat, run file, .npy or dataset folder"},
    {"bench", stun::cli::cmd_bench, "time kNN + every metric against a plain matrix product"},
    {"experiment", STUN_FULL_COMMAND(cmd_experiment),
     "table1: train every method, one run file, Table I + nuisance analysis"},
    {"demo", STUN_FULL_COMMAND(cmd_demo),
     "synthetic city -> teacher -> STUN student -> run file -> report"},
};

// Runs a command here, or hands the process to stun-full.
int run_command(const Command& c, const stun::cli::Argv& rest) {
  if (!c.run) stun::cli::run_in_full_binary(std::string("stun ") + c.name);
  stun::cli::install_interrupt_handler();
  return c.run(rest);
}

void print_help() {
  std::cout
      << "STUN Studio " STUN_VERSION
         " - uncertainty-aware visual place recognition (STUN, self-teaching uncertainty)\n\n"
         "usage: stun [--threads N] [--device D] [--allow-outside-root] <command> [options]\n\n"
         "commands:\n";
  for (const auto& c : kCommands) {
    std::cout << "  " << c.name << std::string(15 - std::strlen(c.name), ' ') << c.summary << "\n";
  }
  std::cout << "\nglobal options:\n"
               "  --threads N   threads for BLAS/LibTorch/OpenMP (default: all cores)\n"
               "  --device D    auto, cpu or cuda: where models train and embed (default\n"
               "                auto: CUDA when this LibTorch sees a GPU, else the CPU)\n"
               "  --allow-outside-root\n"
               "                read images whose names are absolute or leave their root\n"
               "                folder with '..' (refused by default)\n"
               "  --help        this help; 'stun <command> --help' for a command's options\n"
               "  --version     print the version\n";
}

// The value of a global option given as `NAME V` or `NAME=V` anywhere.
// `missing` says what the option expects when NAME is last.
std::optional<std::string> global_value(const std::vector<std::string>& args,
                                        const std::string& name, const char* missing) {
  for (size_t i = 0; i < args.size(); ++i) {
    if (args[i] == name) {
      if (i + 1 >= args.size()) throw stun::StunError(name + " expects " + missing);
      return args[i + 1];
    }
    if (args[i].rfind(name + "=", 0) == 0) return args[i].substr(name.size() + 1);
  }
  return std::nullopt;
}

// --threads N; 0 (all cores) when absent.
int thread_option(const std::vector<std::string>& args) {
  const auto v = global_value(args, "--threads", "a positive integer");
  if (!v) return 0;
  try {
    size_t used = 0;
    const int n = std::stoi(*v, &used);
    if (used == v->size() && n >= 1) return n;
  } catch (const std::exception&) {
  }
  throw stun::StunError("--threads expects a positive integer, got '" + *v + "'");
}

// --device D; "auto" when absent.
std::string device_option(const std::vector<std::string>& args) {
  return global_value(args, "--device", "auto, cpu or cuda").value_or("auto");
}

}  // namespace

int main(int argc, char** argv) {
  stun::keep_freed_memory();
  stun::cli::remember_arguments(argc, argv);
  std::vector<std::string> args(argv + 1, argv + argc);
  try {
    // Global options before the command.
    size_t pos = 0;
    while (pos < args.size() && args[pos].rfind("--", 0) == 0) {
      if (args[pos] == "--help" || args[pos] == "-h") {
        print_help();
        return 0;
      }
      if (args[pos] == "--version") {
        std::cout << "stun " STUN_VERSION "\n";
        return 0;
      }
      if (args[pos] == "--allow-outside-root")
        pos += 1;
      else if (args[pos] == "--threads" || args[pos] == "--device")
        pos += 2;
      else if (args[pos].rfind("--threads=", 0) == 0 || args[pos].rfind("--device=", 0) == 0)
        pos += 1;
      else
        throw stun::StunError("unknown option '" + args[pos] + "' (see 'stun --help')");
    }
    const std::string device = device_option(args);
#ifdef STUN_FULL_BINARY
    stun::use_thread_count_in_torch();
    stun::set_thread_count(thread_option(args));
    stun::set_device(device);
#else
    // The light commands run no model; stun-full checks "cuda" against its
    // LibTorch.
    if (device != "auto" && device != "cpu" && device != "cuda")
      throw stun::StunError("--device expects auto, cpu or cuda, got '" + device + "'");
    stun::set_thread_count(thread_option(args));
#endif
    if (pos >= args.size()) {
      // No command: the GUI when there is a display to show it on.
      if (stun::cli::display_available()) {
#ifdef STUN_FULL_BINARY
        return stun::cli::cmd_gui({});
#else
        stun::cli::run_in_full_binary("the desktop application");
#endif
      }
      print_help();
      return 0;
    }
    // --allow-outside-root anywhere: image names may leave their roots.
    for (const std::string& a : args)
      if (a == "--allow-outside-root") stun::set_allow_outside_root(true);
    const std::string name = args[pos];
    std::vector<std::string> rest;
    for (size_t i = 0; i < args.size(); ++i) {
      if (i == pos) continue;
      // Global --threads before the command is already applied; pass the
      // rest, where the command's own parser also accepts --threads.
      if (i < pos || args[i] == "--allow-outside-root") continue;
      rest.push_back(args[i]);
    }
    for (const auto& c : kCommands) {
      if (name == c.name) return run_command(c, rest);
    }
    throw stun::StunError("unknown command '" + name + "' (see 'stun --help')");
  } catch (const stun::Cancelled&) {
    std::cerr << "stun: interrupted; nothing half-written was left behind\n";
    return 130;
  } catch (const stun::StunError& e) {
    std::cerr << "stun: error: " << e.what() << "\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "stun: unexpected error: " << e.what() << "\n";
    return 2;
  }
}
