#include "ui/charts/gallery.h"

#include <QChart>
#include <QFontMetricsF>
#include <QLineSeries>
#include <QPainter>
#include <QPainterPath>
#include <QScatterSeries>
#include <QValueAxis>

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/eval/histogram_spread.h"
#include "core/jobs/figure_data.h"
#include "core/util/error.h"
#include "ui/charts/style.h"

namespace stun::ui {
namespace {

constexpr double kBorder = 3.0;
constexpr double kHistogramHeight = 26.0;

QString fmt(double v, int digits = 3) { return QString::number(v, 'g', digits); }

// An OpenCV image (BGR, BGRA or grey) as an RGB QImage that owns its pixels.
QImage to_qimage(const cv::Mat& bgr) {
  cv::Mat rgb;
  if (bgr.channels() == 1)
    cv::cvtColor(bgr, rgb, cv::COLOR_GRAY2RGB);
  else if (bgr.channels() == 4)
    cv::cvtColor(bgr, rgb, cv::COLOR_BGRA2RGB);
  else
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  if (rgb.depth() != CV_8U) rgb.convertTo(rgb, CV_8U);
  QImage view(rgb.data, rgb.cols, rgb.rows, int(rgb.step), QImage::Format_RGB888);
  return view.copy();
}

}  // namespace

QImage load_image_file(const std::string& path) {
  if (path.empty()) return {};  // a name outside its root (dataset_image_path)
  try {
    return to_qimage(read_image(path));
  } catch (const StunError&) {
    return {};
  }
}

QImage load_dataset_image(const std::string& root, const std::string& name) {
  return load_image_file(dataset_image_path(root, name).string());
}

ImageTile::ImageTile(QImage image, QString path, QColor border, QString caption,
                     QGraphicsItem* parent)
    : QGraphicsWidget(parent),
      image_(std::move(image)),
      path_(std::move(path)),
      border_(border),
      caption_(std::move(caption)) {
  setSizePolicy(QSizePolicy::Preferred, QSizePolicy::Preferred);
}

void ImageTile::set_histogram(const std::array<double, 255>& counts) {
  histogram_ = counts;
  updateGeometry();
}

QSizeF ImageTile::sizeHint(Qt::SizeHint which, const QSizeF& constraint) const {
  const double caption = QFontMetricsF(figure_font(FontRole::Label)).lineSpacing() + 2;
  const double extra = caption + (histogram_ ? kHistogramHeight + 2 : 0.0);
  if (which == Qt::MinimumSize) return QSizeF(24, 18 + extra);
  if (which == Qt::PreferredSize) return QSizeF(96, 72 + extra);
  return QGraphicsWidget::sizeHint(which, constraint);
}

void ImageTile::paint(QPainter* painter, const QStyleOptionGraphicsItem*, QWidget*) {
  const QFontMetricsF fm(figure_font(FontRole::Label));
  const double caption_h = fm.lineSpacing() + 2;
  const double hist_h = histogram_ ? kHistogramHeight + 2 : 0.0;
  const QRectF area = rect().adjusted(1, 1, -1, -(caption_h + hist_h));
  // Keep the image's aspect ratio (4:3 for a missing one) inside the area.
  const double aspect = image_.isNull() ? 4.0 / 3.0 : double(image_.width()) / image_.height();
  QSizeF size(area.width(), area.width() / aspect);
  if (size.height() > area.height()) size = QSizeF(area.height() * aspect, area.height());
  const QRectF frame(area.left() + (area.width() - size.width()) / 2, area.top(), size.width(),
                     size.height());
  const QRectF inner = frame.adjusted(kBorder, kBorder, -kBorder, -kBorder);
  painter->fillRect(frame, border_);
  if (image_.isNull()) {
    // Placeholder: light grey, hatched, crossed, labelled.
    painter->fillRect(inner, QColor(235, 235, 235));
    painter->fillRect(inner, QBrush(QColor(200, 200, 200), Qt::BDiagPattern));
    QPen cross(QColor(150, 150, 150));
    cross.setWidthF(0.8);
    painter->setPen(cross);
    painter->drawLine(inner.topLeft(), inner.bottomRight());
    painter->drawLine(inner.topRight(), inner.bottomLeft());
    painter->setFont(figure_font(FontRole::Label));
    painter->setPen(kInkColour);
    painter->fillRect(QRectF(inner.left(), inner.center().y() - fm.lineSpacing() / 2, inner.width(),
                             fm.lineSpacing()),
                      Qt::white);
    painter->drawText(inner, Qt::AlignCenter, "image missing");
  } else {
    painter->drawImage(inner, image_);
  }
  double y = frame.bottom() + 1;
  if (histogram_) {
    const QRectF h(frame.left(), y + 1, frame.width(), kHistogramHeight);
    painter->fillRect(h, QColor(248, 248, 248));
    const double peak = std::max(1.0, *std::max_element(histogram_->begin(), histogram_->end()));
    QPainterPath path(QPointF(h.left(), h.bottom()));
    for (size_t i = 0; i < histogram_->size(); ++i) {
      const double x = h.left() + h.width() * (double(i) + 0.5) / double(histogram_->size());
      path.lineTo(x, h.bottom() - h.height() * (*histogram_)[i] / peak);
    }
    path.lineTo(h.right(), h.bottom());
    path.closeSubpath();
    painter->fillPath(path, QColor(90, 90, 90));
    painter->setPen(QPen(QColor(180, 180, 180), 0.5));
    painter->drawRect(h);
    y = h.bottom() + 1;
  }
  painter->setFont(figure_font(FontRole::Label));
  painter->setPen(kInkColour);
  painter->drawText(QRectF(rect().left(), y, rect().width(), caption_h),
                    Qt::AlignHCenter | Qt::AlignTop,
                    fm.elidedText(caption_, Qt::ElideRight, rect().width()));
}

std::unique_ptr<Figure> make_pair_gallery(const MethodData& method, const RunFile& run, int pairs,
                                          MissingImages* missing) {
  STUN_CHECK(method.eval->has_uncertainty && method.record, "gallery needs an uncertainty");
  const PlaceDataset& d = run.dataset;
  const Retrieval& r = method.record->retrieval;
  auto fig = std::make_unique<Figure>(
      "gallery_" + method.label,
      "Most certain and most uncertain queries of " + method.label +
          " and their top-1 matches (purple: query, green: correct, red: wrong)",
      QSizeF(576, 215));
  int row = 0;
  for (const bool uncertain : {false, true}) {
    fig->add(new TextBlock(uncertain ? "most\nuncertain" : "most\ncertain", FontRole::Axis,
                           Qt::AlignCenter),
             row, 0);
    int col = 1;
    for (int64_t q : extreme_queries(*method.eval, pairs, uncertain)) {
      const int64_t top1 = r.preds(q, 0);
      const bool correct = method.eval->correct[size_t(q)] != 0;
      const std::string& qn = d.q_images[size_t(q)];
      const std::string& dn = d.db_images[size_t(top1)];
      QImage qi = load_dataset_image(d.q_root, qn), di = load_dataset_image(d.db_root, dn);
      const QString qp = QString::fromStdString(dataset_image_path(d.q_root, qn).string());
      const QString dp = QString::fromStdString(dataset_image_path(d.db_root, dn).string());
      if (missing && qi.isNull()) missing->push_back(qp.toStdString());
      if (missing && di.isNull()) missing->push_back(dp.toStdString());
      fig->add(new ImageTile(qi, qp, kQueryColour,
                             "q" + QString::number(q) + "  u " + fmt(method.eval->u[size_t(q)], 6)),
               row, col++);
      fig->add(new ImageTile(di, dp, correct ? kCorrectColour : kWrongColour,
                             QString(correct ? "correct" : "wrong") + "  " +
                                 QString::number(metres_between(d, q, top1), 'f', 0) + " m"),
               row, col++);
    }
    ++row;
  }
  fig->set_column_stretch(0, 0);
  return fig;
}

std::unique_ptr<Figure> make_matches_figure(const MethodData& method, const RunFile& run, int64_t q,
                                            int k, MissingImages* missing) {
  STUN_CHECK(method.record, "matches figure needs a record");
  const PlaceDataset& d = run.dataset;
  const Retrieval& r = method.record->retrieval;
  STUN_CHECK_GE(q, 0, "query out of range");
  STUN_CHECK_LT(q, r.num_queries(), "query out of range");
  k = int(std::min<int64_t>(std::max(1, k), r.k()));
  const std::string& qn = d.q_images[size_t(q)];
  auto fig =
      std::make_unique<Figure>("matches_" + method.label + "_q" + QString::number(q),
                               "Query " + QString::number(q) + " (" + shown_text(qn) +
                                   ") and its top-" + QString::number(k) + " matches by " +
                                   method.label + " (purple: query, green: correct, red: wrong)",
                               QSizeF(110.0 * (k + 1), 150));
  auto tile = [&](const std::string& root, const std::string& name, QColor border,
                  const QString& caption, int col) {
    QImage img = load_dataset_image(root, name);
    const QString path = QString::fromStdString(dataset_image_path(root, name).string());
    if (missing && img.isNull()) missing->push_back(path.toStdString());
    fig->add(new ImageTile(img, path, border, caption), 0, col);
  };
  const bool has_u = method.eval && method.eval->has_uncertainty;
  tile(d.q_root, qn, kQueryColour,
       "query " + QString::number(q) + (has_u ? "  u " + fmt(method.eval->u[size_t(q)], 6) : ""),
       0);
  for (int i = 0; i < k; ++i) {
    const int64_t j = r.preds(q, i);
    const bool correct = std::binary_search(run.positives.begin(q), run.positives.end(q), j);
    tile(d.db_root, d.db_images[size_t(j)], correct ? kCorrectColour : kWrongColour,
         "#" + QString::number(i + 1) + "  d " + fmt(r.dists(q, i), 4) + "  " +
             QString::number(metres_between(d, q, j), 'f', 0) + " m",
         i + 1);
  }
  return fig;
}

std::vector<int64_t> queries_to_export(const MethodData& method, bool only_wrong,
                                       int64_t most_uncertain) {
  STUN_CHECK(method.eval, "queries_to_export needs an evaluation");
  const MethodEvaluation& e = *method.eval;
  std::vector<int64_t> out;
  for (int64_t q : e.queries)
    if (!only_wrong || !e.correct[size_t(q)]) out.push_back(q);
  if (most_uncertain > 0) {
    STUN_CHECK(e.has_uncertainty, "most uncertain needs an uncertainty");
    std::stable_sort(out.begin(), out.end(),
                     [&](int64_t a, int64_t b) { return e.u[size_t(a)] > e.u[size_t(b)]; });
    if (int64_t(out.size()) > most_uncertain) out.resize(size_t(most_uncertain));
  }
  return out;
}

std::unique_ptr<Figure> make_query_figure(const MethodData& method, const RunFile& run,
                                          const std::vector<double>& hs, int count,
                                          MissingImages* missing) {
  STUN_CHECK(method.eval->has_uncertainty, "query figure needs an uncertainty");
  const PlaceDataset& d = run.dataset;
  const MethodEvaluation& e = *method.eval;
  auto fig = std::make_unique<Figure>(
      "queries_" + method.label,
      "Low- and high-uncertainty queries of " + method.label +
          " with grey-level histograms; mean histogram spread (HS) per uncertainty bin",
      QSizeF(576, 560));
  int row = 0;
  for (const bool uncertain : {false, true}) {
    fig->add(new TextBlock(uncertain ? "high\nuncertainty" : "low\nuncertainty", FontRole::Axis),
             row, 0);
    int col = 1;
    for (int64_t q : extreme_queries(e, count, uncertain)) {
      const std::string& qn = d.q_images[size_t(q)];
      const QString qp = QString::fromStdString(dataset_image_path(d.q_root, qn).string());
      cv::Mat pixels;
      try {
        pixels = read_image(dataset_image_path(d.q_root, qn));
      } catch (const StunError&) {
        if (missing) missing->push_back(qp.toStdString());
      }
      const QImage image = pixels.empty() ? QImage() : to_qimage(pixels);
      QString caption = "u " + fmt(e.u[size_t(q)], 6);
      if (q < int64_t(hs.size()) && !std::isnan(hs[size_t(q)]))
        caption += "  HS " + QString::number(hs[size_t(q)], 'f', 2);
      auto* tile = new ImageTile(image, qp, kQueryColour, caption);
      if (!pixels.empty()) tile->set_histogram(grey_histogram(pixels));
      fig->add(tile, row, col++);
    }
    ++row;
  }

  const Bins& bins = e.calibration.bins;
  const std::vector<double> mean = mean_per_bin(bins, hs);
  auto* chart = new QChart;
  chart->setObjectName("hs_per_bin");
  apply_chart_style(chart);
  const int n = int(bins.num_bins());
  auto* x = make_value_axis("uncertainty bin (1 = least uncertain)", 0.5, n + 0.5, "%d",
                            std::min(n, 10) + 1);
  x->setTickType(QValueAxis::TicksDynamic);
  x->setTickAnchor(1);
  x->setTickInterval(std::max(1, (n + 9) / 10));
  double hi = 0.1;
  for (const auto& members : bins.members) {
    for (int64_t q : members) {
      if (q < int64_t(hs.size()) && !std::isnan(hs[size_t(q)])) hi = std::max(hi, hs[size_t(q)]);
    }
  }
  auto* y = make_value_axis("histogram spread", 0.0, std::ceil(hi * 10.0 + 0.5) / 10.0, "%.1f", 5);
  chart->addAxis(x, Qt::AlignBottom);
  chart->addAxis(y, Qt::AlignLeft);
  auto* scatter = new QScatterSeries;
  scatter->setName("HS per query");
  scatter->setMarkerSize(3.0);
  scatter->setColor(QColor(150, 150, 150, 150));
  scatter->setBorderColor(Qt::transparent);
  for (int64_t b = 0; b < n; ++b) {
    for (int64_t q : bins.members[size_t(b)]) {
      if (q < int64_t(hs.size()) && !std::isnan(hs[size_t(q)]))
        scatter->append(double(b + 1), hs[size_t(q)]);
    }
  }
  attach(chart, scatter, x, y);
  auto* line = new QLineSeries;
  line->setName("mean HS");
  for (int b = 0; b < n; ++b) {
    if (!std::isnan(mean[size_t(b)])) line->append(b + 1, mean[size_t(b)]);
  }
  QPen pen(method.colour);
  pen.setWidthF(1.8);
  line->setPen(pen);
  line->setPointsVisible(true);
  line->setMarkerSize(5.0);
  attach(chart, line, x, y);
  fig->add_chart(chart, row, 0, 1, count + 1);
  fig->set_row_stretch(0, 3);
  fig->set_row_stretch(1, 3);
  fig->set_row_stretch(row, 5);
  return fig;
}

}  // namespace stun::ui
