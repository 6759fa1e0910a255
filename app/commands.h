#pragma once
// One function per subcommand; each returns the process exit code and lets
// StunError propagate to main(), which prints it and exits non-zero.

#include <string>
#include <vector>

namespace stun::cli {

using Argv = std::vector<std::string>;

int cmd_eval(const Argv& args);
int cmd_info(const Argv& args);
int cmd_bench(const Argv& args);
int cmd_demo(const Argv& args);
int cmd_synth(const Argv& args);
int cmd_embed(const Argv& args);
int cmd_train_teacher(const Argv& args);
int cmd_train_student(const Argv& args);
int cmd_report(const Argv& args);
int cmd_gui(const Argv& args);
int cmd_train_baseline(const Argv& args);
int cmd_experiment(const Argv& args);
int cmd_import(const Argv& args);
int cmd_export(const Argv& args);

}  // namespace stun::cli
