#pragma once
// The Qt application the chart, report and GUI code needs, created inside
// the command that needs it: the platform given (--platform), else the
// environment's, else offscreen when there is no display at all.

#include <QApplication>

#include <memory>
#include <string>

#include "app/full_binary.h"  // display_available

namespace stun::cli {

std::unique_ptr<QApplication> make_application(const std::string& platform = {});

}  // namespace stun::cli
