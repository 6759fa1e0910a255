#pragma once
// Shows a Figure from ui/charts (the object the report exports) in a
// QGraphicsView, scaled to fill the view without shrinking its fonts below
// their paper size. The context menu exports it to PNG, SVG or PDF.

#include <QGraphicsView>
#include <QString>

QT_BEGIN_NAMESPACE
class QMenu;
QT_END_NAMESPACE

#include <filesystem>
#include <memory>

#include "ui/charts/figure.h"

namespace stun::ui {

class FigureView : public QGraphicsView {
  Q_OBJECT
 public:
  explicit FigureView(QWidget* parent = nullptr);
  ~FigureView() override;

  // Shows `figure` (replacing the previous one, which is deleted).
  void set_figure(std::unique_ptr<Figure> figure);
  Figure* figure() const { return figure_; }
  // Whether the figure keeps its paper proportions (composite figures, the
  // square map) instead of being laid out at the view's aspect.
  void set_keep_aspect(bool keep);
  // A message instead of a figure ("no method with an uncertainty").
  void set_message(const QString& text);
  // Lays the figure out again after it changed in place.
  void refit() { fit(); }

  // Exports the figure; the format follows the extension (.png, .svg, .pdf).
  // Throws StunError on an unknown extension or a failed write.
  void export_to(const std::filesystem::path& path);

 protected:
  void resizeEvent(QResizeEvent* event) override;
  void contextMenuEvent(QContextMenuEvent* event) override;
  // Lays the figure out for the viewport (after a resize, a new figure, an export).
  void fit();
  // Called at the end of every fit(), with the figure laid out.
  virtual void laid_out() {}
  // Extra entries above the export entries of the context menu.
  virtual void add_context_actions(QMenu& /*menu*/) {}

 private:
  QGraphicsScene* scene_;
  Figure* figure_ = nullptr;
  bool keep_aspect_ = false;
  QGraphicsSimpleTextItem* message_ = nullptr;
};

}  // namespace stun::ui
