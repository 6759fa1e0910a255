#pragma once
// The Qt application the chart, report and GUI code needs, created inside
// the command that needs it: the platform given (--platform), else the
// environment's, else offscreen when there is no display at all.

#include <QApplication>

#include <memory>
#include <string>

namespace stun::cli {

std::unique_ptr<QApplication> make_application(const std::string& platform = {});

// Whether a window can be shown: a display (X11 or Wayland) is set and the
// platform is not offscreen/minimal.
bool display_available();

}  // namespace stun::cli
