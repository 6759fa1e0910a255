#pragma once
// Datasets laid out with positions in the file names (VPR-datasets-downloader
// convention): <root>/images/<split>/{database,queries}/@east@north@...@.jpg

#include <filesystem>
#include <string>

#include "core/io/place_dataset.h"

namespace stun {

// Parses easting and northing from a file name "@<east>@<north>@...".
// Returns false when the name does not follow the convention.
bool parse_utm_from_name(const std::string& filename, double& east, double& north);

// Reads one split. `root` may be the dataset root (then `split` is required),
// or the split folder holding database/ and queries/ directly. Images are
// sorted by name; roots are set. Throws StunError naming the folder or file.
PlaceDataset read_folder_layout(const std::filesystem::path& root, const std::string& split = "");

}  // namespace stun
