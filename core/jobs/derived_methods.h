#pragma once
// Derived uncertainty methods: for a method of a run (its ranking), the
// training-free per-query uncertainties of core/eval/derived_uncertainty.h
// (L2, PA, SUE) as further methods of kind "derived", named
// "<base>:<kind>" ("teacher:sue"). They share the base method's retrieval,
// so every metric and view treats them as it treats a learned variance.
// They are computed when a run is opened and never written to a run file.

#include <string>
#include <vector>

#include "core/eval/derived_uncertainty.h"
#include "core/eval/uncertainty.h"
#include "core/io/run_file.h"

namespace stun {

struct DerivedOptions {
  std::vector<DerivedKind> kinds{DerivedKind::L2, DerivedKind::PA, DerivedKind::SUE};
  // Base methods by name; empty: default_derived_bases(run).
  std::vector<std::string> bases;
  bool explicit_bases = false;  // `bases` was asked for (even if empty: none)
  // Named bases that cannot give a kind are an error; false: a note.
  bool strict = true;
  SueOptions sue;
  // For every method the run holds a geometric verification of
  // (/verification/<method>, core/jobs/verify_job.h): "<method>:inliers" and
  // "<method>:rerank" (docs/metrics.md, "Geometric verification").
  bool verified = true;
};

// The two methods derived from a verification of `base` (whose record
// `base` is): ":inliers", its ranking with u = 1 / (1 + inliers of the
// top-1); ":rerank", its top-k re-ordered by descending inliers (ties by
// ascending distance, deeper ranks as they were), u from the new top-1.
// A pair recorded as missing (-1) counts as 0 inliers.
MethodRecord inliers_method(const MethodRecord& base, const VerificationRecord& v);
MethodRecord rerank_method(const MethodRecord& base, const VerificationRecord& v);

// The bases used when none are named: every stored method without a
// variance of its own (the teachers, external descriptors without
// variances), in run order.
std::vector<std::string> default_derived_bases(const RunFile& run);

// The name of a derived method: "<base>:<kind>" (kinds "inliers" and
// "rerank" for the verified ones).
std::string derived_name(const std::string& base, DerivedKind kind);

// Adds the derived methods to `run` (after its stored methods), replacing
// any derived ones it already holds. Returns notes for what could not be
// derived where the caller did not insist: a kind whose K the base's
// retrieval lacks, a base without positions. Throws StunError for an unknown
// base name, and (strict) for a named base that cannot give a kind.
// A pfe_mls base ranks by -MLS score, not by distance: its derived methods
// read the squared L2 distances of its stored means along its own ranking,
// which needs the descriptors loaded.
std::vector<std::string> add_derived_methods(RunFile& run, const DerivedOptions& opt);

// Removes every derived method.
void remove_derived_methods(RunFile& run);

// A method's scalar uncertainty per query: a derived method's own values,
// else the reduction of its query variances; empty without either.
std::vector<double> query_uncertainty(const MethodRecord& m, Reduction r = Reduction::MeanSigmaSq);

}  // namespace stun
