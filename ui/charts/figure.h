#pragma once
// A figure: one QGraphicsWidget holding a grid of charts, image strips and
// text, laid out at a paper size in points (style.h). The GUI shows a figure
// (or one of its charts) in a view; the report exports the same object to
// PNG, SVG and PDF (export.h), so the figure on screen is the figure on paper.

#include <QGraphicsWidget>
#include <QList>
#include <QSizeF>
#include <QString>

#include "ui/charts/style.h"

QT_BEGIN_NAMESPACE
class QChart;
class QGraphicsGridLayout;
class QGraphicsLayoutItem;
QT_END_NAMESPACE

namespace stun::ui {

// A block of text (a title, a caption, a note) that takes part in layouts.
class TextBlock : public QGraphicsWidget {
 public:
  // `wrap_width` (points) is the width the preferred height is computed
  // for; 0 for a narrow label sized to its longest line.
  TextBlock(const QString& text, FontRole role, Qt::Alignment align = Qt::AlignCenter,
            double wrap_width = 0.0, QGraphicsItem* parent = nullptr);
  const QString& text() const { return text_; }
  void set_text(const QString& text);
  void paint(QPainter* painter, const QStyleOptionGraphicsItem*, QWidget*) override;

 protected:
  QSizeF sizeHint(Qt::SizeHint which, const QSizeF& constraint = QSizeF()) const override;

 private:
  QString text_;
  QFont font_;
  Qt::Alignment align_;
  double wrap_width_;
};

class Figure : public QGraphicsWidget {
 public:
  // `name` is the file stem ("reliability"); `title` is drawn on top unless
  // empty; `paper_size` in points.
  Figure(const QString& name, const QString& title, QSizeF paper_size);

  const QString& name() const { return name_; }
  void set_name(const QString& name) { name_ = name; }
  const QString& title() const { return title_; }
  // A new title for a figure made with one (figures updated in place).
  void set_title(const QString& title);
  QSizeF paper_size() const { return paper_size_; }
  void set_paper_size(QSizeF size) { paper_size_ = size; }

  // Places an item in the grid below the title (row 0 is the first row
  // under it). The figure takes ownership.
  void add(QGraphicsLayoutItem* item, int row, int col, int row_span = 1, int col_span = 1);
  // Same for a chart, which is also listed by charts().
  void add_chart(QChart* chart, int row, int col, int row_span = 1, int col_span = 1);
  void set_row_stretch(int row, int stretch);
  void set_column_stretch(int col, int stretch);

  // The charts in the order they were added (tests read the drawn numbers
  // back from their series; the GUI may show one on its own).
  const QList<QChart*>& charts() const { return charts_; }
  // The chart whose objectName() is `object_name`, or null.
  QChart* chart(const QString& object_name) const;

  // Scatter series of at least kLightMarkerPoints points are drawn with
  // light markers on screen (prefer_light_markers in style.h). Every export turns them
  // into vector markers for its drawing and back (export.cpp), so PDF and
  // SVG keep vector circles. On: every large scatter series light; off:
  // none. light_markers(): some series is light.
  void set_light_markers(bool on);
  bool light_markers() const;

  void paint(QPainter* painter, const QStyleOptionGraphicsItem*, QWidget*) override;

 private:
  QString name_, title_;
  TextBlock* title_block_ = nullptr;
  QSizeF paper_size_;
  QGraphicsGridLayout* grid_;
  QList<QChart*> charts_;
};

}  // namespace stun::ui
