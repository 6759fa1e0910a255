#pragma once
// The calibration figures: the reliability diagram (per-bin metric against
// the target confidence, the ideal line dotted, bin counts as bars beneath,
// ECE in the legend) and the per-bin panel of the released evaluation
// (count, r@N, mAP@N and AP per bin, each with its weighted linear trend).
// Only methods with an uncertainty appear; callers check there is one.

#include <QString>

#include <memory>
#include <vector>

#include "core/eval/recognition.h"
#include "ui/charts/figure.h"
#include "ui/charts/method_data.h"

QT_BEGIN_NAMESPACE
class QChart;
QT_END_NAMESPACE

namespace stun::ui {

// objectName "reliability". x is the bin index (0 = least uncertain, tick
// labels show the target C_i), left y the metric, right y the query count
// of each bin. Series: "<method> (ECE <metric> x.xxx)" lines with one point
// per non-empty bin at (i, m(B_i)); "ideal" at (i, C_i); one bar set per
// method (label = method name) with the bin counts.
QChart* make_reliability_chart(const std::vector<MethodData>& methods, const MetricSpec& metric);

// The chart above, titled, as a figure named "reliability_<metric>".
std::unique_ptr<Figure> make_reliability_figure(const std::vector<MethodData>& methods,
                                                const MetricSpec& metric);

// Per-bin panel of one method, named "bins_<method>": charts "bin_counts"
// (bar set "queries"), "recall", "map" (a line per N named "r@N" / "mAP@N",
// point (i, value) for bin i, and its trend "r@N trend"), "ap" ("AP", "AP trend").
std::unique_ptr<Figure> make_bin_panel_figure(const MethodData& method);

}  // namespace stun::ui
