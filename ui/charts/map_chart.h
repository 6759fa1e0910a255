#pragma once
// Map of database and query positions (UTM metres), queries coloured by the
// method's uncertainty (or by correctness for a method without one), wrong
// top-1 matches marked.

#include <cstdint>
#include <memory>
#include <vector>

#include "core/io/run_file.h"
#include "ui/charts/figure.h"
#include "ui/charts/method_data.h"

QT_BEGIN_NAMESPACE
class QChart;
QT_END_NAMESPACE

namespace stun::ui {

// Number of uncertainty levels the map colours queries by.
inline constexpr int kMapLevels = 5;

// The most database positions the map draws. A larger database (Pittsburgh250k,
// SF-XL) is thinned to one position per cell of a square grid, the cell the
// smallest power-of-two multiple of span/2048 that keeps at most this many:
// the database's footprint at screen resolution, without a marker per image
// (250,000 of them took seconds to lay out).
inline constexpr int64_t kMapDatabasePoints = 20000;

// The rows of `utm` (metres, east and north) the map draws: all of them up
// to `budget`, else the first row in each occupied grid cell, in row order.
// `cell_m` (if given) receives the cell side, 0 when nothing was thinned.
std::vector<int64_t> map_database_points(const MatrixD& utm, int64_t budget = kMapDatabasePoints,
                                         double* cell_m = nullptr);

// objectName "map". Scatter series: "database" (map_database_points); with an uncertainty one per
// level, "u <lo>-<hi>" (equal-count levels over the evaluated queries,
// least uncertain first), else "correct" and "wrong"; and "wrong top-1"
// rings on every evaluated query whose top-1 is wrong. Positions are shown
// relative to the south-west corner of the data.
QChart* make_map_chart(const MethodData& method, const RunFile& run);
std::unique_ptr<Figure> make_map_figure(const MethodData& method, const RunFile& run);

}  // namespace stun::ui
