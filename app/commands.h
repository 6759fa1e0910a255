#pragma once
// One definition per subcommand (app/cli.h): it declares the command's
// options on its CLI11 command and returns what runs it. The run returns the
// process exit code and lets StunError propagate to main(), which prints it
// and exits non-zero.

#include "app/cli.h"

namespace stun::cli {

Run define_eval(CLI::App& cmd);
Run define_info(CLI::App& cmd);
Run define_bench(CLI::App& cmd);
Run define_import(CLI::App& cmd);
Run define_decide(CLI::App& cmd);
Run define_verify(CLI::App& cmd);
Run define_demo(CLI::App& cmd);
Run define_synth(CLI::App& cmd);
Run define_embed(CLI::App& cmd);
Run define_train_teacher(CLI::App& cmd);
Run define_train_student(CLI::App& cmd);
Run define_train_baseline(CLI::App& cmd);
Run define_report(CLI::App& cmd);
Run define_gui(CLI::App& cmd);
Run define_experiment(CLI::App& cmd);
Run define_export(CLI::App& cmd);

}  // namespace stun::cli
