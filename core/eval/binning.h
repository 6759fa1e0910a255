#pragma once
// Uncertainty bins: the STUN "zoomed" bins of the released evaluation (the
// headline) and equal-mass bins (a labelled variant).

#include <cstdint>
#include <string>
#include <vector>

namespace stun {

enum class BinningKind { Zoomed, EqualMass };
std::string to_string(BinningKind k);
BinningKind parse_binning(const std::string& text);  // "zoomed", "equal-mass"

struct Bins {
  BinningKind kind = BinningKind::Zoomed;
  std::vector<double> edges;                  // M edges, M-1 bins
  std::vector<std::vector<int64_t>> members;  // query indices per bin; bin 0 least uncertain
  std::vector<double> confidence;             // target C_i = (M-1-i)/(M-1)
  int zoom_k = 0;                             // zoom steps taken (zoomed only)
  int64_t left_out = 0;                       // queries above the final top edge
  int64_t num_bins() const { return int64_t(members.size()); }
  std::vector<int64_t> counts() const;
};

// `u` is indexed by query; only `queries` (the evaluated ones) are binned.
// num_edges = M >= 2 (11 gives 10 bins). Throws StunError on M < 2 or no queries.
Bins zoomed_bins(const std::vector<double>& u, const std::vector<int64_t>& queries,
                 int num_edges = 11);

// M-1 bins of (nearly) equal count by rank of u (ties by query index);
// edges are the u values at the boundaries.
Bins equal_mass_bins(const std::vector<double>& u, const std::vector<int64_t>& queries,
                     int num_edges = 11);

Bins make_bins(BinningKind kind, const std::vector<double>& u, const std::vector<int64_t>& queries,
               int num_edges);

// Index of the bin that holds query q, or -1.
std::vector<int64_t> bin_of_query(const Bins& b, int64_t num_queries);

}  // namespace stun
