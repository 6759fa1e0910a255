#pragma once
// The released STUN evaluation's result pickle (docs/formats.md, "Released STUN
// result pickle"), read with the project's bounded unpickler
// (core/torchio/numpy_pickle.h) and turned into a run file with the split's
// structure file. SUE (Zaffar et al.) reads and writes the same objects.
//
// The nine objects, pickle.dump'ed one after another:
//   mu_q, mu_db, sigma_q, sigma_db   float32; sigma is already exp(s), the
//                                    variance (stored as sigma^2)
//   preds, dists                     faiss IndexFlatL2 top-K: int64 and
//                                    float32 squared L2
//   gt                               object array of int64 arrays: positives
//   whole_mu, whole_var              every image, database rows first
// mu_q, sigma_q, preds, dists and gt hold only the queries with a positive
// (in the structure file's order); whole_* hold all of them.

#include <filesystem>
#include <string>
#include <vector>

#include "core/io/place_dataset.h"
#include "core/io/run_file.h"
#include "core/util/matrix.h"
#include "core/util/progress.h"

namespace stun {

struct StunPickle {
  MatrixF mu_q, mu_db, sigma_q, sigma_db;
  MatrixI64 preds;
  MatrixF dists;
  std::vector<std::vector<int64_t>> gt;
  MatrixF whole_mu, whole_var;
};

// Reads the nine objects. Throws StunError naming the file and the object
// ("object 5 (preds)") when one is missing, not an array, of another dtype
// or rank, or when the shapes disagree with each other.
StunPickle read_stun_pickle(const std::filesystem::path& path);

struct StunPickleImport {
  std::string name = "stun";  // the run file's method name
  std::string kind = "stun";  // its kind
  // Notes for what was checked but not fatal (positives that differ from
  // the structure file's), filled by run_from_stun_pickle.
  std::vector<std::string> notes;
};

// A run file of one method from the pickle and its split: all queries'
// descriptors and variances from whole_*, the pickle's own top-K for the
// queries with a positive (so its numbers are reproduced exactly) and an
// exact kNN for the culled ones. Checks, naming `pickle_name` and
// `structure_name` in every message: the database and query
// counts against whole_*, that the queries with a positive within the STUN
// radius are exactly as many as the pickle's per-query rows and that their
// descriptors are whole_mu's rows of those queries, and mu_db against
// whole_mu's database rows.
RunFile run_from_stun_pickle(const StunPickle& pickle, const PlaceDataset& dataset,
                             const std::string& pickle_name, const std::string& structure_name,
                             StunPickleImport& import, const JobContext& ctx = {});

// The whole import, as `stun import stun-pickle`, `stun eval FILE.pickle`
// and the GUI do it: the structure file with its image roots (db_root and
// q_root, else the dataset folder's rule, else none, with a note that the
// images are not found), the pickle, the run.
RunFile import_stun_pickle(const std::filesystem::path& pickle,
                           const std::filesystem::path& structure,
                           const std::filesystem::path& db_root,
                           const std::filesystem::path& q_root, StunPickleImport& import,
                           const JobContext& ctx = {});

}  // namespace stun
