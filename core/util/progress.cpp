#include "core/util/progress.h"

#include "core/util/error.h"

namespace stun {

void JobContext::check_stop() const {
  if (stop && stop()) throw Cancelled();
}

}  // namespace stun
