#pragma once
// Spearman's rank correlation: Pearson's correlation of the ranks, ties
// given their average rank (as scipy.stats.spearmanr).

#include <vector>

namespace stun {

// Ranks 1..N, ties averaged.
std::vector<double> average_ranks(const std::vector<double>& x);

// Spearman's rho of x and y (same length >= 2). NaN when either is constant.
// Throws StunError for different lengths.
double spearman(const std::vector<double>& x, const std::vector<double>& y);

}  // namespace stun
