#pragma once
// What the synthetic city allows and Pittsburgh does not: per method, the
// Spearman rank correlation between the predicted per-query uncertainty
// (mean of sigma^2; docs/metrics.md "Query attributes and nuisance
// analysis") and each ground-truth nuisance of the query, read from the
// city's DIR/structure/synthcity_<split>_queries.csv.

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "core/eval/evaluation.h"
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

// The query attributes of a dataset that uncertainty is correlated with:
// every number attribute, and for each text attribute with 2 to 12 levels one
// 0/1 indicator per level ("view_direction=Sideways"). In dataset order.
std::vector<std::pair<std::string, std::vector<double>>> correlatable_attributes(
    const PlaceDataset& d);

struct AttributeCorrelations {
  std::vector<std::string> attributes;  // correlatable_attributes() names
  std::vector<int64_t> counts;          // queries with a value, per attribute
  std::vector<NuisanceRow> rows;        // per method with an uncertainty: rho per attribute
  bool empty() const { return attributes.empty() || rows.empty(); }
};

// Spearman's rho between each method's per-query uncertainty (a learned
// variance's mean, or a derived score) and each correlatable attribute, over
// the queries where the attribute is known (NaN dropped).
AttributeCorrelations attribute_correlations(const RunFile& run);

// Attribute rows, one column per method: a text table for the terminal, and CSV.
std::string format_attribute_correlations(const AttributeCorrelations& c);
std::string attribute_correlations_csv(const AttributeCorrelations& c);

// One method's per-query uncertainty against one number attribute, for the
// nuisance scatter: the evaluated queries with a known value, the mean
// attribute and uncertainty per bin (one bin per distinct value when there
// are at most `num_bins` of them, else equal-count bins along the
// attribute), and Spearman's rho over the points.
struct AttributeScatter {
  std::vector<int64_t> queries;
  std::vector<double> x, u;
  std::vector<char> correct;
  std::vector<double> bin_x, bin_u;
  double rho = 0;
};
AttributeScatter attribute_scatter(const MethodEvaluation& e, const Attribute& a,
                                   int num_bins = 10);

}  // namespace stun
