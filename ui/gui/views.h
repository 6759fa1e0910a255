#pragma once
// The registry of the window's views: ui/gui/views.def lists them.

#include <vector>

namespace stun::ui {

class View;

// One of each registered view, newly made, in the order of views.def. The
// window takes their widgets (and so the views) into its own.
std::vector<View*> make_registered_views();

}  // namespace stun::ui
