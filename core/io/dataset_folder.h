#pragma once
// Where a dataset's files are, by one rule for every command and the GUI.
// A dataset folder holds its structure files in structure/ (or directly)
// and its images in database/ and queries/ beside that structure/ folder
// (the synthetic city's and the NetVLAD release's layout), or beside the
// structure file itself.

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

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

// The per-image table `<stem>_queries.csv` or `<stem>_database.csv` beside
// a structure file (the synthetic city writes both per split, with its
// nuisance ground truth); empty when there is none.
std::filesystem::path image_table_of(const std::filesystem::path& structure,
                                     const std::string& side);

// Every column of a per-image table except index, image and the positions,
// as attributes in the order of `names` (rows matched on the `image`
// column): numbers when every cell is one, else text. Throws StunError
// naming the file for a missing image column or a name without a row.
std::vector<Attribute> read_attribute_table(const std::filesystem::path& csv,
                                            const std::vector<std::string>& names);

// Reads `structure` and sets its image roots: `db_root` and `q_root` when
// given (each must be a folder), else image_root_of(). Attaches the
// attributes of image_table_of() when there are tables. Throws StunError
// naming the file or folder at fault.
PlaceDataset read_dataset_split(const std::filesystem::path& structure,
                                const std::filesystem::path& db_root = {},
                                const std::filesystem::path& q_root = {});

// What `stun embed --data` and the GUI's embedding accept: a NetVLAD
// structure file (with its image roots), or an MSLS root or city folder
// (core/io/msls.h) with the cities to read.
struct DatasetSource {
  std::filesystem::path path;
  std::filesystem::path db_root, q_root;  // structure files only
  std::vector<std::string> cities;        // MSLS only; empty: every train_val city
  bool keep_panoramas = false;            // MSLS only
};

// One dataset per place: a structure file gives one (named ""), an MSLS
// folder one per city (named after it). Throws StunError naming the path at
// fault, or an option that does not apply to the kind of dataset given.
std::vector<std::pair<std::string, PlaceDataset>> read_dataset_source(const DatasetSource& s);

}  // namespace stun
