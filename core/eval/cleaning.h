#pragma once
// Query cleaning (sparsification): recall@1 as the most uncertain queries are
// removed, with the oracle that removes wrong queries first.

#include <cstdint>
#include <vector>

namespace stun {

struct CleaningCurve {
  std::vector<double> fractions;  // 0, 1/steps, ..., (steps-1)/steps
  std::vector<double> recall1;    // recall@1 of the kept queries
  std::vector<double> oracle;     // same, wrong queries removed first
  double improvement = 0.0;       // recall1.back() - recall1.front()
  double ausc = 0.0;              // trapezoidal area under recall1 over fractions
  double ause = 0.0;              // trapezoidal area of (oracle - recall1)
};

// `u` and `correct` are indexed by query; only `queries` take part. For
// fraction f the first floor(f*N) queries by descending u (ties by lower
// query index) are dropped. steps = 10 gives 0, 0.1, ..., 0.9.
CleaningCurve query_cleaning(const std::vector<double>& u, const std::vector<char>& correct,
                             const std::vector<int64_t>& queries, int steps = 10);

}  // namespace stun
