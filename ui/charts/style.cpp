#include "ui/charts/style.h"

#include <QAbstractAxis>
#include <QChart>
#include <QGraphicsLayout>
#include <QImage>
#include <QLegend>
#include <QLegendMarker>
#include <QPainter>
#include <QScatterSeries>
#include <QValueAxis>

#include <algorithm>
#include <array>
#include <cmath>

#include "core/util/text.h"

namespace stun::ui {

QString shown_text(std::string_view s) { return QString::fromStdString(shown(s)); }

QColor method_colour(int index) {
  // Okabe-Ito without its green and vermilion (too close to the border
  // colours), then darker tones: twelve distinct colours, enough for the ten
  // methods of `stun experiment table1`.
  static const std::array<QColor, 12> kPalette{
      QColor(0, 114, 178),  QColor(230, 159, 0),   QColor(86, 180, 233), QColor(204, 121, 167),
      QColor(0, 0, 0),      QColor(0, 95, 115),    QColor(110, 70, 20),  QColor(100, 100, 160),
      QColor(150, 150, 40), QColor(120, 120, 120), QColor(140, 40, 110), QColor(40, 60, 120)};
  const int n = int(kPalette.size());
  return kPalette[size_t(((index % n) + n) % n)];
}

QColor uncertainty_colour(double t) {
  // A viridis-like ramp from dark blue (certain) to yellow (uncertain).
  static const std::array<QColor, 5> kStops{QColor(68, 1, 84), QColor(59, 82, 139),
                                            QColor(33, 145, 140), QColor(94, 201, 98),
                                            QColor(253, 231, 37)};
  if (!std::isfinite(t)) t = 0.0;
  t = std::clamp(t, 0.0, 1.0) * double(kStops.size() - 1);
  const size_t i = std::min(size_t(t), kStops.size() - 2);
  const double f = t - double(i);
  const QColor& a = kStops[i];
  const QColor& b = kStops[i + 1];
  return QColor(int(std::lround(a.red() + f * (b.red() - a.red()))),
                int(std::lround(a.green() + f * (b.green() - a.green()))),
                int(std::lround(a.blue() + f * (b.blue() - a.blue()))));
}

QStringList distinct_numbers(const std::vector<double>& values, int min_digits) {
  constexpr int kMaxDigits = 9;
  QStringList out;
  for (int digits = std::max(1, min_digits); digits <= kMaxDigits; ++digits) {
    out.clear();
    for (double v : values) out << QString::number(v, 'g', digits);
    bool distinct = true;
    for (size_t a = 0; a < values.size() && distinct; ++a) {
      for (size_t b = a + 1; b < values.size() && distinct; ++b) {
        if (values[a] != values[b] && out[int(a)] == out[int(b)]) distinct = false;
      }
    }
    if (distinct) break;
  }
  return out;
}

QFont figure_font(FontRole role) {
  QFont f("DejaVu Sans");
  f.setStyleHint(QFont::SansSerif);
  int size = 9;
  switch (role) {
    case FontRole::Title:
      size = 11;
      f.setBold(true);
      break;
    case FontRole::Axis:
      size = 9;
      break;
    case FontRole::Tick:
      size = 8;
      break;
    case FontRole::Legend:
      size = 8;
      break;
    case FontRole::Label:
      size = 8;
      break;
    case FontRole::Note:
      size = 9;
      f.setItalic(true);
      break;
  }
  f.setPixelSize(size);
  return f;
}

void apply_chart_style(QChart* chart, const QString& title) {
  chart->setAnimationOptions(QChart::NoAnimation);
  chart->setBackgroundRoundness(0);
  chart->setDropShadowEnabled(false);
  chart->setBackgroundBrush(Qt::white);
  chart->setBackgroundPen(Qt::NoPen);
  chart->setMargins(QMargins(4, 4, 4, 4));
  chart->layout()->setContentsMargins(0, 0, 0, 0);
  chart->setTitleFont(figure_font(FontRole::Title));
  chart->setTitleBrush(kInkColour);
  if (!title.isEmpty()) chart->setTitle(title);
  QLegend* legend = chart->legend();
  legend->setAlignment(Qt::AlignBottom);
  legend->setFont(figure_font(FontRole::Legend));
  legend->setLabelColor(kInkColour);
  legend->setMarkerShape(QLegend::MarkerShapeFromSeries);
}

void style_axis(QAbstractAxis* axis, const QString& title) {
  axis->setTitleText(title);
  axis->setTitleFont(figure_font(FontRole::Axis));
  axis->setTitleBrush(kInkColour);
  axis->setLabelsFont(figure_font(FontRole::Tick));
  axis->setLabelsColor(kInkColour);
  axis->setLinePenColor(kInkColour);
  axis->setGridLineColor(kGridColour);
  QPen minor(kGridColour);
  minor.setStyle(Qt::DotLine);
  axis->setMinorGridLinePen(minor);
}

QValueAxis* make_value_axis(const QString& title, double min, double max, const QString& format,
                            int ticks) {
  auto* axis = new QValueAxis;
  style_axis(axis, title);
  axis->setRange(min, max);
  axis->setLabelFormat(format);
  axis->setTickCount(ticks);
  return axis;
}

void prefer_light_markers(QScatterSeries* s, qsizetype points) {
  if ((points < 0 ? s->count() : points) < kLightMarkerPoints) return;
  // The marker the series would draw: its size, fill and border.
  const double size = s->markerSize();
  const int px = std::max(2, int(std::ceil(size)) + 2);
  QImage img(px, px, QImage::Format_ARGB32_Premultiplied);
  img.fill(Qt::transparent);
  QPainter p(&img);
  p.setRenderHint(QPainter::Antialiasing);
  const QColor border = s->borderColor();
  p.setPen(border.alpha() == 0 ? QPen(Qt::NoPen) : QPen(border, 1.0));
  p.setBrush(s->color());
  const QRectF r((px - size) / 2, (px - size) / 2, size, size);
  if (s->markerShape() == QScatterSeries::MarkerShapeRectangle)
    p.drawRect(r);
  else
    p.drawEllipse(r);
  p.end();
  s->setLightMarker(img);
  s->setProperty(kLightMarkerProperty, true);
}

void attach(QChart* chart, QAbstractSeries* series, QAbstractAxis* x, QAbstractAxis* y) {
  if (auto* s = qobject_cast<QScatterSeries*>(series)) prefer_light_markers(s);
  chart->addSeries(series);
  series->attachAxis(x);
  series->attachAxis(y);
}

namespace {
// Set on hidden markers: QLegendMarker::isVisible() also reads false for
// every marker of a chart that is not shown yet, so it cannot be counted.
const char* const kHiddenMarker = "stun_hidden_marker";
}  // namespace

void hide_marker(QLegendMarker* marker) {
  marker->setVisible(false);
  marker->setProperty(kHiddenMarker, true);
}

void hide_from_legend(QChart* chart, QAbstractSeries* series) {
  for (QLegendMarker* m : chart->legend()->markers(series)) hide_marker(m);
}

QSizeF one_chart_size(size_t methods) { return methods > 4 ? QSizeF(576, 324) : QSizeF(432, 324); }

void fit_legend(QChart* chart) {
  // One row at the bottom holds about four short entries; more entries, or
  // long ones ("teacher:sue (AUC-PR 0.877)"), would be cut, so they go to
  // the right, one per line.
  int shown = 0;
  qsizetype chars = 0;
  for (QLegendMarker* m : chart->legend()->markers()) {
    if (m->property(kHiddenMarker).toBool()) continue;
    ++shown;
    chars += m->label().size();
  }
  chart->legend()->setAlignment(shown > 4 || chars > 80 ? Qt::AlignRight : Qt::AlignBottom);
}

QValueAxis* make_round_axis(const QString& title, double lo, double hi) {
  if (!std::isfinite(lo) || !std::isfinite(hi)) lo = 0, hi = 1;
  if (hi <= lo) {
    const double pad = std::max(std::abs(lo) * 0.05, 1e-3);
    lo -= pad;
    hi += pad;
  }
  const double raw = (hi - lo) / 5.0;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = 10 * mag;
  for (double f : {1.0, 2.0, 5.0}) {
    if (f * mag >= raw) {
      step = f * mag;
      break;
    }
  }
  const double a = std::floor(lo / step + 1e-9) * step, b = std::ceil(hi / step - 1e-9) * step;
  const int decimals = std::max(0, int(-std::floor(std::log10(step) + 1e-9)));
  auto* axis = make_value_axis(title, a, b, "%." + QString::number(decimals) + "f", 6);
  axis->setTickType(QValueAxis::TicksDynamic);
  axis->setTickAnchor(a);
  axis->setTickInterval(step);
  return axis;
}

}  // namespace stun::ui
