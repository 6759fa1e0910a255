// stun info of a model or an image, in the light `stun`: the command runs
// again in stun-full (app/full_binary.h, app/info_full.h).

#include "app/full_binary.h"
#include "app/info_full.h"

namespace stun::cli {

void info_model(const std::filesystem::path& p) {
  run_in_full_binary("stun info of the model file " + p.string());
}

void info_image(const std::filesystem::path& p) {
  run_in_full_binary("stun info of the image " + p.string());
}

}  // namespace stun::cli
