#include "app/qt_app.h"

#include <cstdlib>
#include <vector>

namespace stun::cli {

std::unique_ptr<QApplication> make_application(const std::string& platform) {
  // The platform goes to Qt as its own -platform argument, not through the
  // environment (setenv is not thread-safe, and LibTorch's and OpenBLAS's
  // threads exist by now).
  std::string chosen = platform;
  if (chosen.empty() && !std::getenv("QT_QPA_PLATFORM") && !display_available())
    chosen = "offscreen";
  // QApplication keeps argc and argv for its lifetime: one per process.
  static std::vector<std::string> args;
  static std::vector<char*> argv;
  static int argc = 0;
  args = {"stun"};
  if (!chosen.empty()) args.insert(args.end(), {"-platform", chosen});
  argv.clear();
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  argc = int(args.size());
  return std::make_unique<QApplication>(argc, argv.data());
}

}  // namespace stun::cli
