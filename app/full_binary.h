#pragma once
// `stun` is two executables. `stun` itself links neither LibTorch, Qt nor
// OpenCV's codecs: it runs eval, info, bench and import, whose start-up would
// otherwise be LibTorch's static initialisers and the loading of some 300
// shared libraries (0.67 s of a 3.1 s `stun eval`, docs/benchmarks.md).
// Every other command, and `stun info` of a model or an image, replaces the
// process with `stun-full` (execv, the same arguments), which holds every
// command.

#include <filesystem>
#include <string>
#include <vector>

namespace stun::cli {

// The process's own arguments, kept for run_in_full_binary. Call first in main.
void remember_arguments(int argc, char** argv);

// The arguments remember_arguments kept (argv[0] first).
const std::vector<std::string>& remembered_arguments();

// Where stun-full is: beside this executable (the build tree), else
// ../libexec/stun/ from it (an installed tree). Empty when it is in neither.
std::filesystem::path full_binary_path();

// Replaces this process with stun-full and the remembered arguments. Returns
// only by throwing StunError, naming what is missing and why it is needed.
[[noreturn]] void run_in_full_binary(const std::string& what);

// Whether a window can be shown: a display (X11 or Wayland) is set and the
// platform is not offscreen/minimal.
bool display_available();

}  // namespace stun::cli
