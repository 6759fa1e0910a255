#pragma once
// The tests' synthetic city: the `tiny` preset rendered once into a
// folder (about 2 s), and its splits with their image roots.

#include <cstdint>
#include <filesystem>
#include <string>

#include "core/io/place_dataset.h"

namespace stun::testing {

// Renders the tiny city into `dir` unless a complete one is there, with
// `db_per_split` database images and `queries_per_split` queries per split
// (0: the preset's) and `seed`. Returns the test split's structure file.
std::filesystem::path make_tiny_city(const std::filesystem::path& dir, int64_t db_per_split = 0,
                                     int64_t queries_per_split = 0, uint64_t seed = 3);

// Split `split` ("train", "val", "test") of the city in `dir`, image roots set.
PlaceDataset tiny_city_split(const std::filesystem::path& dir, const std::string& split);

}  // namespace stun::testing
