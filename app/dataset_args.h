#pragma once
// Finding a split's structure file and image roots from command-line options.

#include <filesystem>
#include <string>

#include "app/args.h"
#include "core/io/place_dataset.h"
#include "core/model/presets.h"
#include "core/train/bad_image.h"
#include "core/train/teacher.h"

namespace stun::cli {

// The <name>_<split>.mat in a structure folder (or a dataset folder with
// structure/ inside), with its image roots: --db-root/--q-root, or the
// dataset's database/ and queries/ folders.
PlaceDataset split_from(const std::filesystem::path& data, const std::string& split, const Args& a);

// --preset NAME (default `fallback`) with every --set FIELD=VALUE applied.
Preset preset_from_args(const Args& a, const std::string& fallback = "cpu");

// Lists images a training run skipped (--skip-bad-images) on stderr.
void print_skipped_images(const std::vector<BadImage>& bad, const std::filesystem::path& out_dir);

// What every trainer's command line sets the same way: the train and val
// splits of `data`, the preset (--preset, --set), the output folder, --seed,
// --resume, --max-steps and --skip-bad-images. `Options` is
// TeacherTrainOptions, StudentTrainOptions or PfeTrainOptions.
template <class Options>
void set_training_options(Options& o, const std::filesystem::path& data,
                          const std::filesystem::path& out, const Args& a) {
  o.train = split_from(data, "train", a);
  o.val = split_from(data, "val", a);
  o.preset = preset_from_args(a);
  o.out_dir = out;
  o.seed = uint64_t(a.get_int("seed", 1));
  o.resume = a.has("resume");
  o.max_steps_per_epoch = a.get_int("max-steps", 0);
  o.skip_bad_images = a.has("skip-bad-images");
}

// One line per finished teacher-loop epoch (teacher, MC Dropout, BTL), with
// a header line before the first; `header` records that it was printed.
void print_teacher_epoch(const EpochRecord& e, bool& header);

}  // namespace stun::cli
