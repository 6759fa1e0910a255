#pragma once
// What the synthetic city allows and Pittsburgh does not: per method, the
// Spearman rank correlation between the predicted per-query uncertainty
// (mean of sigma^2, evaluation.md) and each ground-truth nuisance of the
// query, read from the city's DIR/structure/synthcity_<split>_queries.csv.

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "core/io/run_file.h"

namespace stun {

// The nuisance columns analysed, in table order: occluded_fraction,
// view_openness, contrast, blur_sigma_px, haze.
const std::vector<std::string>& nuisance_columns();

// Per-query values of the nuisance columns, in the order of `q_images`
// (rows are matched by the CSV's `image` column). Throws StunError naming
// the file for a missing column, a query absent from the file, or a value
// that is not a number.
std::map<std::string, std::vector<double>> read_query_nuisances(
    const std::filesystem::path& csv, const std::vector<std::string>& q_images);

struct NuisanceRow {
  std::string method;
  std::vector<double> rho;  // one per nuisance column (NaN when undefined)
};

// One row per method of the run with a variance (Ds > 0), in run order.
std::vector<NuisanceRow> nuisance_correlations(
    const RunFile& run, const std::map<std::string, std::vector<double>>& nuisances);

// The table as CSV (method, then one column per nuisance) and Markdown.
std::string format_nuisance_csv(const std::vector<NuisanceRow>& rows);
std::string format_nuisance_markdown(const std::vector<NuisanceRow>& rows);

}  // namespace stun
