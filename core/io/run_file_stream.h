#pragma once
// Writing a run file piece by piece (docs/formats.md "Run file"), so that a run
// of any size is written without holding its descriptors: `stun embed`
// writes each database block as the network computes it. The data go to a
// temporary beside the target (".NAME.tmp-PID-N"); commit() marks the file
// as a run (its root "format" attribute is written last) and renames it. A
// stream destroyed without commit(), by an exception or a cancelled job,
// removes the temporary; a killed process leaves one that no reader takes
// for a run and that the next write to that folder removes. write_run_file()
// writes through the same stream.

#include <filesystem>
#include <memory>
#include <vector>

#include "core/io/run_file.h"

namespace stun {

class RunFileStream {
 public:
  // Whether the arrays passed in still need their values checked (finite,
  // variances not negative). write_run_file() has checked them already.
  enum class Values { kCheck, kChecked };

  // Checks `run`'s dataset, positives and texts, and writes its root
  // attributes ("created", "tool"), /dataset and its positives. The run's
  // methods and curves are not written here. Throws StunError naming `path`.
  RunFileStream(const std::filesystem::path& path, const RunFile& run,
                Values values = Values::kCheck);
  ~RunFileStream();
  RunFileStream(const RunFileStream&) = delete;
  RunFileStream& operator=(const RunFileStream&) = delete;

  // Adds /methods/NAME with m's attributes (kind, backbone, loss,
  // checkpoint, input_size, notes, warning) and its arrays at their full
  // shapes: D = m.dim, Ds = m.sigma_dim, retrieval depth k (at most the
  // database's size); `db_variances` stores db_sigma_sq (Ds > 0 only).
  // Returns the method's number for the calls below.
  int add_method(const MethodRecord& m, int64_t k, bool db_variances = true);
  // The method's next query rows, in order (all Nq at once, or in blocks):
  // rows x D, and rows x Ds when Ds > 0 (otherwise empty).
  void write_queries(int method, const MatrixF& mu, const MatrixF& sigma_sq);
  // The method's next database rows, in order: rows x D, and rows x Ds
  // when it stores database variances (otherwise empty).
  void write_database(int method, const MatrixF& mu, const MatrixF& sigma_sq);
  int64_t database_rows_written(int method) const;
  void write_retrieval(int method, const Retrieval& r);
  // The geometric verification of a method added above (at most one per
  // method), written at commit() after the methods, as
  // /verification/<method>/inliers (int32, Nq x k) with its settings.
  void write_verification(const VerificationRecord& v);

  // Checks that every method's arrays were written in full, writes the
  // training curves and the "format" attribute, closes the file and renames
  // it to the target.
  void commit(const std::vector<TrainingCurves>& training);

  const std::filesystem::path& path() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stun
