#pragma once
// `stun info` of the files that need stun-full: a model (this project's
// checkpoint, a torch.save file or TorchScript) needs LibTorch to load, and an
// image OpenCV's codecs, whose libraries (GDAL among them) take a third of a
// second to load. stun-full describes them (info_full.cpp); the light `stun`
// hands the whole command to stun-full (info_light.cpp).

#include <filesystem>

namespace stun::cli {

void info_model(const std::filesystem::path& p);

// A JPEG or PNG, decoded whole: a damaged image says so.
void info_image(const std::filesystem::path& p);

}  // namespace stun::cli
