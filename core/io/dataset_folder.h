#pragma once
// Where a dataset's files are, by one rule for every command and the GUI.
// A dataset folder holds its structure files in structure/ (or directly)
// and its images in database/ and queries/ beside that structure/ folder
// (the synthetic city's and the NetVLAD release's layout), or beside the
// structure file itself.

#include <filesystem>
#include <string>

#include "core/io/place_dataset.h"

namespace stun {

// The one *_<split>.mat structure file of the dataset folder `data` (in
// data/structure/ or in data/). Throws StunError naming the folder when
// there is none or more than one.
std::filesystem::path find_structure_file(const std::filesystem::path& data,
                                          const std::string& split);

// The image folder `folder` ("database" or "queries") that belongs to
// `structure`: ../<folder> beside its structure/ folder, else <folder>
// beside the file. Throws StunError naming the structure file, and the
// option that sets the folder, when neither exists.
std::filesystem::path image_root_of(const std::filesystem::path& structure,
                                    const std::string& folder);

// Reads `structure` and sets its image roots: `db_root` and `q_root` when
// given (each must be a folder), else image_root_of(). Throws StunError
// naming the file or folder at fault.
PlaceDataset read_dataset_split(const std::filesystem::path& structure,
                                const std::filesystem::path& db_root = {},
                                const std::filesystem::path& q_root = {});

}  // namespace stun
