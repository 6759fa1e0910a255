#pragma once
// An image that is missing or cannot be decoded, found before training.
// No torch here: the CLI and GUI include it.

#include <string>

namespace stun {

struct BadImage {
  std::string path;
  std::string problem;
};

}  // namespace stun
