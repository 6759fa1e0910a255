#pragma once
// Finding a split's structure file and image roots from command-line options.

#include <filesystem>
#include <string>

#include "app/args.h"
#include "core/io/place_dataset.h"

namespace stun::cli {

// The <name>_<split>.mat in a structure folder (or a dataset folder with
// structure/ inside), with its image roots: --db-root/--q-root, or the
// dataset's database/ and queries/ folders.
PlaceDataset split_from(const std::filesystem::path& data, const std::string& split, const Args& a);

}  // namespace stun::cli
