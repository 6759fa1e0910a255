#pragma once
// Reader for plain Python pickles of numpy arrays: a file written by calling
// pickle.dump several times, as the released STUN evaluation (and SUE) save
// their results (docs/formats.md, "Released STUN result pickle"). The same
// bounded pickle machine as the torch.save reader (core/torchio/pickle.h),
// in its numpy dialect: protocols 2 to 5 (FRAME, BYTEARRAY8, in-band
// PickleBuffer data), numpy's _reconstruct + __setstate__ and _frombuffer
// under both numpy.core and numpy._core, dtypes with their byte order,
// object arrays of arrays. Any other global or opcode is refused with a
// message that names it; nothing is imported or executed.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace stun {

struct NumpyArray {
  std::string dtype;  // numpy descr with byte order: "<f4", "<i8", "|b1", "|O8"
  std::vector<int64_t> shape;
  bool fortran = false;
  std::string bytes;                // raw data in C (or, fortran, F) order; numeric dtypes
  std::vector<NumpyArray> objects;  // elements in C order; object arrays ("|O8")

  int64_t numel() const;
  bool is_object() const { return dtype.size() > 1 && dtype[1] == 'O'; }
  std::string shape_text() const;  // "(7000, 2048)"
};

// One pickled object of the file: an array, or something else, described.
struct PickledObject {
  bool is_array = false;
  NumpyArray array;
  std::string description;  // "a numpy array", "a dict", ...
};

// The consecutive pickles of `path`, at most `max_objects` of them. Throws
// StunError naming the file, which pickle (1-based) and the problem: an
// unknown global or opcode, a truncated or damaged pickle, data whose size
// does not match its dtype and shape, or more than max_objects pickles.
std::vector<PickledObject> read_pickle_stream(const std::filesystem::path& path,
                                              size_t max_objects = 64);

// Whether the file starts like a pickle of protocol 2 to 5 (PROTO opcode).
// Never throws.
bool looks_like_pickle(const std::filesystem::path& path);

}  // namespace stun
