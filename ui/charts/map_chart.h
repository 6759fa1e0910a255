#pragma once
// Map of database and query positions (UTM metres), queries coloured by the
// method's uncertainty (or by correctness for a method without one), wrong
// top-1 matches marked.

#include <memory>

#include "core/io/run_file.h"
#include "ui/charts/figure.h"
#include "ui/charts/method_data.h"

QT_BEGIN_NAMESPACE
class QChart;
QT_END_NAMESPACE

namespace stun::ui {

// Number of uncertainty levels the map colours queries by.
inline constexpr int kMapLevels = 5;

// objectName "map". Scatter series: "database"; with an uncertainty one per
// level, "u <lo>-<hi>" (equal-count levels over the evaluated queries,
// least uncertain first), else "correct" and "wrong"; and "wrong top-1"
// rings on every evaluated query whose top-1 is wrong. Positions are shown
// relative to the south-west corner of the data.
QChart* make_map_chart(const MethodData& method, const RunFile& run);
std::unique_ptr<Figure> make_map_figure(const MethodData& method, const RunFile& run);

}  // namespace stun::ui
