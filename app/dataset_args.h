#pragma once
// Finding a split's structure file and image roots from command-line options.

#include <filesystem>
#include <string>

#include "app/args.h"
#include "core/io/place_dataset.h"
#include "core/model/presets.h"
#include "core/train/bad_image.h"

namespace stun::cli {

// The <name>_<split>.mat in a structure folder (or a dataset folder with
// structure/ inside), with its image roots: --db-root/--q-root, or the
// dataset's database/ and queries/ folders.
PlaceDataset split_from(const std::filesystem::path& data, const std::string& split, const Args& a);

// --preset NAME (default `fallback`) with every --set FIELD=VALUE applied.
Preset preset_from_args(const Args& a, const std::string& fallback = "cpu");

// Lists images a training run skipped (--skip-bad-images) on stderr.
void print_skipped_images(const std::vector<BadImage>& bad, const std::filesystem::path& out_dir);

}  // namespace stun::cli
