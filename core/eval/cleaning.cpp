#include "core/eval/cleaning.h"

#include <algorithm>

#include "core/util/error.h"

namespace stun {
namespace {

double trapezoid(const std::vector<double>& x, const std::vector<double>& y) {
  double a = 0.0;
  for (size_t i = 1; i < x.size(); ++i) a += 0.5 * (y[i] + y[i - 1]) * (x[i] - x[i - 1]);
  return a;
}

}  // namespace

CleaningCurve query_cleaning(const std::vector<double>& u, const std::vector<char>& correct,
                             const std::vector<int64_t>& queries, int steps) {
  if (steps < 1) throw StunError("query cleaning needs at least one step");
  if (queries.empty()) throw StunError("query cleaning: no queries");
  std::vector<int64_t> order(queries);
  std::sort(order.begin(), order.end(), [&](int64_t a, int64_t b) {
    return u[size_t(a)] > u[size_t(b)] || (u[size_t(a)] == u[size_t(b)] && a < b);
  });
  const int64_t n = int64_t(order.size());
  // Correct queries among the kept suffix order[removed..n), for every removal count.
  std::vector<int64_t> correct_suffix(size_t(n + 1), 0);
  for (int64_t i = n - 1; i >= 0; --i) {
    correct_suffix[size_t(i)] =
        correct_suffix[size_t(i + 1)] + (correct[size_t(order[size_t(i)])] ? 1 : 0);
  }
  const int64_t total_correct = correct_suffix[0], total_wrong = n - total_correct;

  CleaningCurve c;
  for (int s = 0; s < steps; ++s) {
    const int64_t removed = int64_t(s) * n / steps;  // floor(f * N), f = s / steps
    const int64_t kept = n - removed;
    c.fractions.push_back(double(s) / double(steps));
    c.recall1.push_back(double(correct_suffix[size_t(removed)]) / double(kept));
    const int64_t oracle_correct = total_correct - std::max<int64_t>(0, removed - total_wrong);
    c.oracle.push_back(double(oracle_correct) / double(kept));
  }
  c.improvement = c.recall1.back() - c.recall1.front();
  c.ausc = trapezoid(c.fractions, c.recall1);
  std::vector<double> gap(c.oracle.size());
  for (size_t i = 0; i < gap.size(); ++i) gap[i] = c.oracle[i] - c.recall1[i];
  c.ause = trapezoid(c.fractions, gap);
  return c;
}

}  // namespace stun
