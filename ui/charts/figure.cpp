#include "ui/charts/figure.h"

#include <QChart>
#include <QFontMetricsF>
#include <QGraphicsGridLayout>
#include <QGraphicsLinearLayout>
#include <QImage>
#include <QPainter>
#include <QScatterSeries>

#include <algorithm>
#include <cmath>

namespace stun::ui {

TextBlock::TextBlock(const QString& text, FontRole role, Qt::Alignment align, double wrap_width,
                     QGraphicsItem* parent)
    : QGraphicsWidget(parent),
      text_(text),
      font_(figure_font(role)),
      align_(align),
      wrap_width_(wrap_width) {
  if (wrap_width > 0)
    setSizePolicy(QSizePolicy::Preferred, QSizePolicy::Fixed);
  else
    setSizePolicy(QSizePolicy::Fixed, QSizePolicy::Preferred);
}

void TextBlock::set_text(const QString& text) {
  text_ = text;
  updateGeometry();
  update();
}

QSizeF TextBlock::sizeHint(Qt::SizeHint which, const QSizeF& constraint) const {
  if (which == Qt::MinimumSize || which == Qt::PreferredSize) {
    const QFontMetricsF fm(font_);
    if (wrap_width_ > 0) {
      const QRectF r = fm.boundingRect(QRectF(0, 0, wrap_width_ - 8, 1e6),
                                       int(align_) | Qt::TextWordWrap, text_);
      return QSizeF(which == Qt::MinimumSize ? 10.0 : wrap_width_, r.height() + 6.0);
    }
    const QRectF r = fm.boundingRect(QRectF(0, 0, 1e6, 1e6), int(align_), text_);
    return QSizeF(r.width() + 10.0, r.height() + 6.0);
  }
  return QGraphicsWidget::sizeHint(which, constraint);
}

void TextBlock::paint(QPainter* painter, const QStyleOptionGraphicsItem*, QWidget*) {
  painter->setFont(font_);
  painter->setPen(kInkColour);
  painter->drawText(rect().adjusted(4, 2, -4, -2), int(align_) | Qt::TextWordWrap, text_);
}

Figure::Figure(const QString& name, const QString& title, QSizeF paper_size)
    : name_(name), title_(title), paper_size_(paper_size) {
  auto* column = new QGraphicsLinearLayout(Qt::Vertical);
  column->setContentsMargins(6, 6, 6, 6);
  column->setSpacing(2);
  if (!title.isEmpty()) {
    title_block_ = new TextBlock(title, FontRole::Title, Qt::AlignCenter, paper_size.width() - 12);
    column->addItem(title_block_);
  }
  grid_ = new QGraphicsGridLayout;
  grid_->setSpacing(4);
  column->addItem(grid_);
  column->setStretchFactor(grid_, 1);
  setLayout(column);
  resize(paper_size);
}

void Figure::set_title(const QString& title) {
  title_ = title;
  if (title_block_) title_block_->set_text(title);
}

void Figure::add(QGraphicsLayoutItem* item, int row, int col, int row_span, int col_span) {
  grid_->addItem(item, row, col, row_span, col_span);
}

void Figure::add_chart(QChart* chart, int row, int col, int row_span, int col_span) {
  chart->setMinimumSize(60, 60);
  add(chart, row, col, row_span, col_span);
  charts_.push_back(chart);
}

void Figure::set_row_stretch(int row, int stretch) { grid_->setRowStretchFactor(row, stretch); }
void Figure::set_column_stretch(int col, int stretch) {
  grid_->setColumnStretchFactor(col, stretch);
}

void Figure::set_light_markers(bool on) {
  for (QChart* c : charts_) {
    for (QAbstractSeries* a : c->series()) {
      auto* s = qobject_cast<QScatterSeries*>(a);
      if (!s) continue;
      if (on) {
        prefer_light_markers(s);
      } else if (s->property(kLightMarkerProperty).toBool()) {
        s->setLightMarker(QImage());
        s->setProperty(kLightMarkerProperty, false);
      }
    }
  }
}

bool Figure::light_markers() const {
  for (QChart* c : charts_) {
    for (QAbstractSeries* a : c->series())
      if (a->property(kLightMarkerProperty).toBool()) return true;
  }
  return false;
}

QChart* Figure::chart(const QString& object_name) const {
  for (QChart* c : charts_) {
    if (c->objectName() == object_name) return c;
  }
  return nullptr;
}

void Figure::paint(QPainter* painter, const QStyleOptionGraphicsItem*, QWidget*) {
  painter->fillRect(rect(), Qt::white);
}

}  // namespace stun::ui
