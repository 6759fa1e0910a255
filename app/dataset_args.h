#pragma once
// Finding a split's structure file and image roots from command-line options.

#include <filesystem>
#include <string>
#include <vector>

#include "core/io/place_dataset.h"
#include "core/model/presets.h"
#include "core/train/bad_image.h"
#include "core/train/teacher.h"

namespace stun::cli {

// The <name>_<split>.mat in a structure folder (or a dataset folder with
// structure/ inside), with its image roots: `db_root`/`q_root`, or (empty)
// the dataset's database/ and queries/ folders.
PlaceDataset split_from(const std::filesystem::path& data, const std::string& split,
                        const std::filesystem::path& db_root, const std::filesystem::path& q_root);

// Lists images a training run skipped (--skip-bad-images) on stderr.
void print_skipped_images(const std::vector<BadImage>& bad, const std::filesystem::path& out_dir);

// One line per finished teacher-loop epoch (teacher, MC Dropout, BTL), with
// a header line before the first; `header` records that it was printed.
void print_teacher_epoch(const EpochRecord& e, bool& header);

}  // namespace stun::cli
