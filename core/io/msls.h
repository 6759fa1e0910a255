#pragma once
// Mapillary Street-Level Sequences (MSLS) folders, read as mapillary_sls's
// datasets/msls.py reads them for im2im evaluation:
//   <root>/train_val/<city>/{database,query}/
//       images/<key>.jpg
//       postprocessed.csv  (pandas index, key, easting, northing, night,
//                           control_panel, view_direction, unique_cluster)
//       raw.csv            (pandas index, key, lon, lat, ca, captured_at, pano)
//       seq_info.csv       (pandas index, key, sequence_key, frame_number)
// Rows of the three tables describe the same images in the same order.
// Positions are postprocessed.csv's UTM easting and northing; panoramas
// (raw.csv pano == True) are left out unless asked for; positives lie within
// 25 m. The test cities (<root>/test/) ship without positions and cannot be
// evaluated here.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/io/place_dataset.h"

namespace stun {

// The MSLS convention for evaluation: positives within 25 m.
inline constexpr double kMslsRadius = 25.0;

struct MslsOptions {
  std::vector<std::string> cities;  // empty: every city of train_val/
  bool keep_panoramas = false;
};

// The cities a folder holds: `root` is the MSLS root (holding train_val/
// and/or test/), or one city's folder (holding database/ and query/).
struct MslsLayout {
  std::filesystem::path root;                // the folder image names are relative to
  std::vector<std::string> train_val, test;  // city folders, sorted
  bool single_city = false;                  // `root` was a city folder
};

// Whether `path` is an MSLS root or city folder (by its layout alone).
bool is_msls_folder(const std::filesystem::path& path);

// Throws StunError naming the folder when it is not MSLS-shaped.
MslsLayout scan_msls(const std::filesystem::path& path);

struct MslsCity {
  std::string name;
  PlaceDataset data;  // names "<city>/database/images/<key>.jpg", roots the layout's root
  int64_t db_panoramas = 0, q_panoramas = 0;  // panoramas left out (or kept)
  bool has_sequences = false;                 // seq_info.csv was read
};

// One city: the images of database/ and query/ with their positions and the
// query attributes night (0/1), control_panel (0/1), view_direction
// (Forward, Backward, Sideways) and, from seq_info.csv, sequence. Throws
// StunError naming the file, line and column at fault: a missing table or
// column, a value that is not a number, tables that disagree, a city left
// empty.
MslsCity read_msls_city(const MslsLayout& layout, const std::string& city,
                        const MslsOptions& opt = {});

// The cities of `opt.cities` (default: every train_val city), in that order.
std::vector<MslsCity> read_msls(const std::filesystem::path& path, const MslsOptions& opt = {});

// "cph,sf" -> {"cph", "sf"} (empty items dropped).
std::vector<std::string> split_city_list(const std::string& text);

}  // namespace stun
