#include "ui/gui/figure_view.h"

#include <QContextMenuEvent>
#include <QFileDialog>
#include <QGraphicsScene>
#include <QGraphicsSimpleTextItem>
#include <QMenu>

#include <algorithm>

#include "core/util/error.h"
#include "ui/charts/export.h"
#include "ui/gui/message.h"

namespace stun::ui {

FigureView::FigureView(QWidget* parent) : QGraphicsView(parent), scene_(new QGraphicsScene(this)) {
  setScene(scene_);
  setRenderHints(QPainter::Antialiasing | QPainter::TextAntialiasing |
                 QPainter::SmoothPixmapTransform);
  setHorizontalScrollBarPolicy(Qt::ScrollBarAlwaysOff);
  setVerticalScrollBarPolicy(Qt::ScrollBarAlwaysOff);
  setFrameShape(QFrame::NoFrame);
  setBackgroundBrush(Qt::white);
  setMouseTracking(true);
  setMinimumSize(320, 240);
}

FigureView::~FigureView() {
  // The scene owns the figure; delete it before the scene goes.
  delete figure_;
  figure_ = nullptr;
}

void FigureView::set_figure(std::unique_ptr<Figure> figure) {
  delete figure_;
  delete message_;
  message_ = nullptr;
  figure_ = figure.release();
  if (figure_) scene_->addItem(figure_);
  fit();
}

void FigureView::set_message(const QString& text) {
  set_figure(nullptr);
  message_ = scene_->addSimpleText(text, figure_font(FontRole::Label));
  message_->setBrush(kInkColour);
  fit();
}

void FigureView::set_keep_aspect(bool keep) {
  keep_aspect_ = keep;
  fit();
}

void FigureView::fit() {
  const QSizeF view = viewport()->size();
  if (figure_ && keep_aspect_) {
    // The paper layout, scaled to fit and centred.
    const QSizeF paper = figure_->paper_size();
    const double s = std::min(view.width() / paper.width(), view.height() / paper.height());
    lay_out(*figure_, paper);
    figure_->setPos(0, 0);
    scene_->setSceneRect(QRectF(QPointF(0, 0), paper));
    resetTransform();
    scale(s, s);
    centerOn(paper.width() / 2, paper.height() / 2);
  } else if (figure_) {
    const QSizeF paper = figure_->paper_size();
    // Scale up to fill the view, never below the paper size; lay the figure
    // out at the view's aspect so the whole viewport is used.
    const double s =
        std::max(1.0, std::min(view.width() / paper.width(), view.height() / paper.height()));
    const QSizeF size(std::max(paper.width() * 0.6, view.width() / s),
                      std::max(paper.height() * 0.6, view.height() / s));
    lay_out(*figure_, size);
    figure_->setPos(0, 0);
    scene_->setSceneRect(QRectF(QPointF(0, 0), size));
    resetTransform();
    scale(s, s);
    centerOn(size.width() / 2, size.height() / 2);
  } else if (message_) {
    resetTransform();
    scene_->setSceneRect(message_->boundingRect().adjusted(-20, -20, 20, 20));
  }
  if (figure_) laid_out();
}

void FigureView::resizeEvent(QResizeEvent* event) {
  QGraphicsView::resizeEvent(event);
  fit();
}

void FigureView::export_to(const std::filesystem::path& path) {
  STUN_CHECK(figure_, "export without a figure");
  const std::string ext = path.extension().string();
  const QSizeF shown = figure_->size();
  if (ext == ".png")
    export_png(*figure_, path);
  else if (ext == ".svg")
    export_svg(*figure_, path);
  else if (ext == ".pdf")
    export_pdf(*figure_, path);
  else
    throw StunError(path.string() + ": unknown figure format '" + ext +
                    "' (use .png, .svg or .pdf)");
  // The export laid the figure out at its paper size; restore the view.
  if (shown != figure_->size()) fit();
}

void FigureView::contextMenuEvent(QContextMenuEvent* event) {
  if (!figure_) return;
  QMenu menu(this);
  add_context_actions(menu);
  if (!menu.isEmpty()) menu.addSeparator();
  const QString stem = figure_->name();
  for (const auto& [label, ext] : {std::pair<QString, QString>{tr("Export as PNG..."), "png"},
                                   {tr("Export as SVG..."), "svg"},
                                   {tr("Export as PDF..."), "pdf"}}) {
    menu.addAction(label, this, [this, stem, ext = ext] {
      const QString file = QFileDialog::getSaveFileName(this, tr("Export figure"), stem + "." + ext,
                                                        ext.toUpper() + " (*." + ext + ")");
      if (file.isEmpty()) return;
      try {
        export_to(file.toStdString());
      } catch (const std::exception& e) {
        show_message(this, MessageKind::Error, tr("Export failed"), QString::fromUtf8(e.what()));
      }
    });
  }
  menu.exec(event->globalPos());
}

}  // namespace stun::ui
