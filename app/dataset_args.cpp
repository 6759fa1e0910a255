#include "app/dataset_args.h"

#include <cstdio>
#include <iostream>

#include "core/io/dataset_folder.h"
#include "core/util/error.h"
#include "core/util/text.h"

namespace stun::cli {
namespace fs = std::filesystem;

PlaceDataset split_from(const fs::path& data, const std::string& split, const fs::path& db_root,
                        const fs::path& q_root) {
  return read_dataset_split(find_structure_file(data, split), db_root, q_root);
}

void print_skipped_images(const std::vector<BadImage>& bad, const fs::path& out_dir) {
  if (bad.empty()) return;
  std::cerr << "skipped " << bad.size() << " missing or undecodable image"
            << (bad.size() == 1 ? "" : "s") << " (listed in "
            << shown((out_dir / "bad_images.txt").string()) << "):\n";
  for (size_t i = 0; i < bad.size() && i < 10; ++i)
    std::cerr << "  " << shown(bad[i].path) << ": " << shown(bad[i].problem) << "\n";
  if (bad.size() > 10) std::cerr << "  ... and " << bad.size() - 10 << " more\n";
}

void print_teacher_epoch(const EpochRecord& e, bool& header) {
  if (!header) {
    // The epoch's seconds, then where they went: the cache refresh, mining,
    // the network steps (of which waiting for images to decode) and validation.
    std::printf("%5s %10s %14s %8s %8s %10s %8s %7s %7s %7s %7s %7s\n", "epoch", "loss",
                "val recall@1", "tuples", "skipped", "lr", "seconds", "cache", "mining", "steps",
                "(wait)", "val");
    header = true;
  }
  std::printf("%5d %10.5f %14.3f %8lld %8lld %10.2e %8.1f %7.1f %7.1f %7.1f %7.1f %7.1f\n",
              e.epoch + 1, e.loss, e.val_recall1, (long long)e.tuples, (long long)e.skipped,
              e.learning_rate, e.seconds, e.seconds_cache, e.seconds_mining, e.seconds_steps,
              e.seconds_decode_wait, e.seconds_validation);
  std::fflush(stdout);
}

}  // namespace stun::cli
