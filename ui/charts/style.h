#pragma once
// One look for every figure, on screen and on paper: the palette (methods
// told apart by colour), the paper's border colours, fonts, and axis helpers.
//
// Scene units are typographic points (1/72 inch): a figure laid out at
// 504 x 324 units is 7 x 4.5 inches on paper. Fonts are set in pixel sizes
// of that unit so every paint device (PNG, SVG, PDF, screen) scales them the
// same way.

#include <QColor>
#include <QFont>
#include <QSizeF>
#include <QString>
#include <QStringList>

#include <string_view>
#include <vector>

QT_BEGIN_NAMESPACE
class QChart;
class QValueAxis;
class QAbstractAxis;
class QAbstractSeries;
class QLegendMarker;
class QScatterSeries;
QT_END_NAMESPACE

namespace stun::ui {

// Text from a file (a method, dataset, image or attribute name) as a figure
// or a widget shows it: control characters escaped (core/util/text.h), so a
// name cannot break a line in a label or make an SVG figure invalid XML.
QString shown_text(std::string_view s);

// The paper's colours for query / top-1 borders.
inline const QColor kCorrectColour(39, 174, 96);
inline const QColor kWrongColour(202, 62, 71);
inline const QColor kQueryColour(155, 89, 182);

inline const QColor kInkColour(40, 40, 40);
inline const QColor kGridColour(225, 225, 225);
inline const QColor kIdealColour(90, 90, 90);
inline const QColor kDatabaseColour(190, 190, 190);

// Colour of the i-th method (a colour-blind-safe qualitative palette that
// avoids the border colours above), cycling after twelve.
QColor method_colour(int index);

// Sequential colour for t in [0, 1] (low -> high uncertainty).
QColor uncertainty_colour(double t);

// `values` as short numbers: the fewest significant digits, at least
// `min_digits` and at most 9, that keep every two values that differ apart
// (a legend of uncertainties 1.00002 ... 1.00121 reads "1.00002-1.00019",
// not "1-1").
QStringList distinct_numbers(const std::vector<double>& values, int min_digits = 3);

enum class FontRole { Title, Axis, Tick, Legend, Label, Note };
// DejaVu Sans at the size of the role, in points (see above).
QFont figure_font(FontRole role);

// White background, no drop shadow, no animation, fonts, legend at the
// bottom, small margins. Sets the title when not empty.
void apply_chart_style(QChart* chart, const QString& title = {});

// A value axis with a title (units in it), range, tick format and grid.
QValueAxis* make_value_axis(const QString& title, double min, double max,
                            const QString& format = "%.1f", int ticks = 6);

// A value axis over [lo, hi] with round ticks: the step is 1, 2 or 5 x 10^k
// (about five intervals), the ends are multiples of it, the labels carry
// as many decimals as the step needs.
QValueAxis* make_round_axis(const QString& title, double lo, double hi);

// Styles an axis created elsewhere (category axes) the same way.
void style_axis(QAbstractAxis* axis, const QString& title);

// Attaches `series` to the chart and to both axes (a large scatter series
// with light markers, prefer_light_markers).
void attach(QChart* chart, QAbstractSeries* series, QAbstractAxis* x, QAbstractAxis* y);

// A scatter series of at least kLightMarkerPoints points draws each point
// as one image (a Qt Charts light marker, the series' own size, fill and
// border) instead of a marker item each: laying out a 7,000-point scatter
// takes about 60 ms instead of 140 (Qt 6.4, this machine), and replacing
// its points in place 2-7 ms. Call it before the series is added to its
// chart or gets its points (the markers are made then). Clicks work the same. The series is marked
// with property kLightMarkerProperty, which Figure::set_light_markers(false) undoes. `points`: the
// number of points it is about to get (-1: its count now); calling it again redraws the image
// (after a change of colour).
void prefer_light_markers(QScatterSeries* series, qsizetype points = -1);

inline constexpr int kLightMarkerPoints = 500;
inline constexpr const char* kLightMarkerProperty = "stun_light_marker";

// Hides the legend entry of `series` (trend lines, labels), or one marker.
void hide_from_legend(QChart* chart, QAbstractSeries* series);
void hide_marker(QLegendMarker* marker);

// Keeps the legend at the bottom while its visible entries fit in one row
// (at most 4); with more (Table I's eight methods) moves it to the right,
// one entry per row, so that no label is elided. Call after adding series.
void fit_legend(QChart* chart);

// The page size (points) of a one-chart figure with `methods` entries: wider
// when fit_legend() will put the legend on the right.
QSizeF one_chart_size(size_t methods);

}  // namespace stun::ui
