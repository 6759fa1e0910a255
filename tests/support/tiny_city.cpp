#include "tests/support/tiny_city.h"

#include "core/io/dataset_folder.h"
#include "core/io/structure_file.h"
#include "core/synth/synth_job.h"

namespace stun::testing {
namespace fs = std::filesystem;

fs::path make_tiny_city(const fs::path& dir, int64_t db_per_split, int64_t queries_per_split,
                        uint64_t seed) {
  if (!synth::synth_dataset_complete(dir)) {
    synth::SynthOptions o;
    o.out = dir;
    o.preset = "tiny";
    o.seed = seed;
    o.db_per_split = db_per_split;
    o.queries_per_split = queries_per_split;
    synth::run_synth(o);
  }
  return dir / "structure" / "synthcity_test.mat";
}

PlaceDataset tiny_city_split(const fs::path& dir, const std::string& split) {
  // As every command reads a split: its image roots, and the per-image
  // tables beside the structure file as attributes.
  return read_dataset_split(dir / "structure" / ("synthcity_" + split + ".mat"), dir / "database",
                            dir / "queries");
}

}  // namespace stun::testing
