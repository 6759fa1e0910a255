#pragma once
// `stun export`: a run's method in files other VPR tools read (docs/formats.md
// "Exports").
//   descriptors  DIR/database_descriptors.npy, DIR/queries_descriptors.npy
//                (the names of gmberton's VPR-methods-evaluation; float32
//                N x D), with database_variances.npy / queries_variances.npy
//                (Ds > 0) and database_utm.npy / queries_utm.npy (float64
//                N x 2, easting and northing)
//   predictions  one file, by format:
//     csv   a header, then one row per query: query (its image name),
//           uncertainty (empty without one), and for rank i = 1..k
//           db_i, distance_i (the stored distance: squared L2, or -MLS),
//           metres_i, correct_i (1 when a positive within the run's radius)
//     txt   one line per query: the query's image path, then the top-k
//           database image paths, space separated (image roots joined)
//     msls  the MSLS submission format: a query key, then the top-k
//           database keys, space separated (a key is the image name's stem)
// Every file is written atomically; nothing is written when a check fails.

#include <filesystem>
#include <string>
#include <vector>

#include "core/io/run_file.h"

namespace stun {

// Throws StunError naming the method when it holds no descriptors (a
// derived method, or a run read without them). Returns the files written.
// The folder owns the set (core/util/output_set.h): a previous export's
// files this one does not write (another method's variances) are removed;
// another command's output, or files of these names stun did not record
// writing, are refused unless `force`. `source` is the run file's path, for
// the folder's record.
std::vector<std::filesystem::path> export_descriptors(const RunFile& run, const std::string& method,
                                                      const std::filesystem::path& dir,
                                                      const std::string& source = {},
                                                      bool force = false);

enum class PredictionFormat { Csv, Txt, Msls };
PredictionFormat parse_prediction_format(const std::string& text);  // throws StunError

// `u` is the method's per-query uncertainty (empty: none); k <= K, 0 for K.
void export_predictions(const RunFile& run, const std::string& method, const std::vector<double>& u,
                        PredictionFormat format, int64_t k, const std::filesystem::path& out);

}  // namespace stun
