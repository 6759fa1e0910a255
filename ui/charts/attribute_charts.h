#pragma once
// Per-query scatters. The nuisance scatter: one method's per-query uncertainty against one
// number attribute of the queries (the synthetic city's nuisance ground
// truth, MSLS's night), with the binned mean and Spearman's rho. The
// paper's fourth claim, that STUN's uncertainty follows what makes a query
// hard, made visible per attribute.

#include <memory>

#include "core/io/place_dataset.h"
#include "core/jobs/method_comparison.h"
#include "ui/charts/figure.h"
#include "ui/charts/method_data.h"

namespace stun::ui {

// Figure "attribute_<method>_<attribute>" holding chart "attribute_scatter":
// scatter series "correct" and "wrong" (attribute, uncertainty) per
// evaluated query with a known value, line series "binned mean" in the
// method's colour; the title states rho and the number of queries. Throws
// StunError for a method without uncertainty or a text attribute.
std::unique_ptr<Figure> make_attribute_figure(const MethodData& method, const Attribute& attribute);

// The method-against-method scatter: figure "versus_<a>_<b>" holding chart
// "versus_scatter", A's uncertainty (x) against B's (y) per evaluated
// query, one scatter series per correctness case named by agreement_label()
// (both right green, both wrong red, only A right in A's colour, only B right
// in B's); the title states Spearman's rho and the number of queries. With
// `ranks` each axis is the uncertainty's rank divided by the number of
// queries (ties averaged; what Spearman's rho correlates), which spreads a
// skewed uncertainty such as STUN's sigma^2 over the whole axis. Throws
// StunError unless both methods have an uncertainty.
std::unique_ptr<Figure> make_versus_figure(const MethodData& a, const MethodData& b,
                                           const MethodComparison& c, bool ranks = false);
// The same figure redrawn in place for another pair, comparison or axis
// choice: new points, names, colours, axes and title without making the
// chart again (a few milliseconds instead of about a hundred at 7,000
// queries). `fig` must come from make_versus_figure.
void update_versus_figure(Figure& fig, const MethodData& a, const MethodData& b,
                          const MethodComparison& c, bool ranks = false);

// The points make_versus_figure draws, in c.queries order: the
// uncertainties, or their ranks over N (in (0, 1]) with `ranks`.
std::pair<std::vector<double>, std::vector<double>> versus_points(const MethodComparison& c,
                                                                  bool ranks);

}  // namespace stun::ui
