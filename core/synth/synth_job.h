#pragma once
// `stun synth` as a job: generate the city, render every split in parallel
// and write the NetVLAD layout (image folders, structure .mat files, query
// nuisance CSVs, manifest). Structure files and the manifest are written
// last and atomically, so an interrupted run leaves none half-written.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/synth/capture.h"
#include "core/util/progress.h"

namespace stun::synth {

inline constexpr const char* kGeneratorVersion = "synthcity-1";
inline constexpr const char* kDatasetName = "synthcity";

struct SynthOptions {
  std::filesystem::path out;
  std::string preset = "demo";
  uint64_t seed = 1;
  int width = 0;                  // 0: the preset's; height follows at 4:3
  int64_t db_per_split = 0;       // 0: the preset's
  int64_t queries_per_split = 0;  // 0: the preset's
  int threads = 0;                // 0: stun::thread_count()
};

struct SplitSummary {
  std::string name;
  int64_t num_db = 0, num_queries = 0;
  int64_t limited_view = 0;      // queries with a limited scene view
  double with_positive_10m = 0;  // share of queries with a database image within 10 m
  double pixel_recall1 = 0;      // raw-pixel baseline (grey 16x16, L2) recall@1 at 10 m
  std::filesystem::path structure_file;
};

struct SynthSummary {
  SynthPreset preset;
  uint64_t seed = 0;
  std::vector<SplitSummary> splits;
  double seconds = 0;
};

// Validates the options (throws StunError for an unknown preset, zero size,
// an unwritable folder), then writes everything below options.out.
SynthSummary run_synth(const SynthOptions& options, const JobContext& ctx = {});

// Whether `dir` holds a complete synthetic dataset (its manifest exists).
bool synth_dataset_complete(const std::filesystem::path& dir);

}  // namespace stun::synth
