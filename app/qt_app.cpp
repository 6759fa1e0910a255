#include "app/qt_app.h"

#include <cstdlib>

namespace stun::cli {

std::unique_ptr<QApplication> make_application(const std::string& platform) {
  if (!platform.empty()) {
    setenv("QT_QPA_PLATFORM", platform.c_str(), 1);
  } else if (!std::getenv("QT_QPA_PLATFORM") && !std::getenv("DISPLAY") &&
             !std::getenv("WAYLAND_DISPLAY")) {
    setenv("QT_QPA_PLATFORM", "offscreen", 1);
  }
  static int argc = 1;
  static char name[] = "stun";
  static char* argv[] = {name, nullptr};
  return std::make_unique<QApplication>(argc, argv);
}

}  // namespace stun::cli
