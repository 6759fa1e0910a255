#pragma once
// NetVLAD / Pittsburgh structure files (`pitts30k_test.mat`): one MATLAB
// struct `dbStruct` with ten fields, as MATLAB v5 or v7.3 (HDF5), names as
// cell arrays or char matrices.

#include <filesystem>

#include "core/io/place_dataset.h"

namespace stun {

// Reads dbStruct. `name` of the result is the file stem without the split
// suffix ("pitts30k" for pitts30k_test.mat). Roots are left empty. Throws
// StunError naming the file and the problem (no dbStruct, missing field,
// wrong shape, count mismatch).
PlaceDataset read_structure_file(const std::filesystem::path& path);

enum class MatVersion { V5, V73 };
enum class NameStorage { Cell, CharMatrix };

// Writes dbStruct with the ten fields in order, atomically.
void write_structure_file(const std::filesystem::path& path, const PlaceDataset& d,
                          MatVersion version = MatVersion::V5,
                          NameStorage names = NameStorage::Cell);

}  // namespace stun
