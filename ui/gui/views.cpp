#include "ui/gui/views.h"

#include "ui/gui/view.h"

namespace stun::ui {

#define STUN_VIEW(factory) View* factory();
#include "ui/gui/views.def"
#undef STUN_VIEW

std::vector<View*> make_registered_views() {
  return {
#define STUN_VIEW(factory) factory(),
#include "ui/gui/views.def"
#undef STUN_VIEW
  };
}

}  // namespace stun::ui
