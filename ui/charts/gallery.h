#pragma once
// Image figures: the pair gallery (most certain and most uncertain query /
// top-1 pairs, the paper's border colours) and the query figure (low- and
// high-uncertainty queries with their grey-level histograms, and the mean
// histogram spread per uncertainty bin). A missing image is drawn as a
// marked placeholder and its path is reported.

#include <QColor>
#include <QImage>
#include <QString>

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/io/run_file.h"
#include "ui/charts/figure.h"
#include "ui/charts/method_data.h"

namespace stun::ui {

// The image at a path already resolved by dataset_image_path(), read with
// OpenCV (the same decoder as the metrics), as a QImage; null when the path
// is empty, or the file is missing or cannot be decoded.
QImage load_image_file(const std::string& path);
// root/name the same way; null when the name leaves its root, too.
QImage load_dataset_image(const std::string& root, const std::string& name);

// One image with a coloured border, a caption and, optionally, its
// grey-level histogram beneath.
class ImageTile : public QGraphicsWidget {
 public:
  ImageTile(QImage image, QString path, QColor border, QString caption,
            QGraphicsItem* parent = nullptr);
  void set_histogram(const std::array<double, 255>& counts);

  bool missing() const { return image_.isNull(); }
  const QString& path() const { return path_; }
  QColor border() const { return border_; }
  const QString& caption() const { return caption_; }

  void paint(QPainter* painter, const QStyleOptionGraphicsItem*, QWidget*) override;

 protected:
  QSizeF sizeHint(Qt::SizeHint which, const QSizeF& constraint = QSizeF()) const override;

 private:
  QImage image_;
  QString path_;
  QColor border_;
  QString caption_;
  std::optional<std::array<double, 255>> histogram_;
};

// Collects the paths of images that could not be shown.
using MissingImages = std::vector<std::string>;

// "gallery_<method>": row "most certain" and row "most uncertain", `pairs`
// query / top-1 pairs each (query border purple, top-1 green or red). The
// tiles are children of the figure (findable as ImageTile). Needs an
// uncertainty.
std::unique_ptr<Figure> make_pair_gallery(const MethodData& method, const RunFile& run,
                                          int pairs = 4, MissingImages* missing = nullptr);

// "matches_<method>_q<query>": one query (purple border, its uncertainty
// when the method has one) beside its top-k matches (green correct, red
// wrong; rank, distance and metres to the query in the caption): what
// `stun export pairs` writes per query.
std::unique_ptr<Figure> make_matches_figure(const MethodData& method, const RunFile& run,
                                            int64_t query, int k, MissingImages* missing = nullptr);

// The queries `stun export pairs` writes: the evaluated ones (only the wrong
// ones with only_wrong), and with most_uncertain > 0 the most uncertain that
// many of them, most uncertain first (the method needs an uncertainty);
// else in query order.
std::vector<int64_t> queries_to_export(const MethodData& method, bool only_wrong,
                                       int64_t most_uncertain);

// "queries_<method>": `count` lowest- and highest-uncertainty queries with
// their grey histograms, and chart "hs_per_bin": series "mean HS" with
// (bin index + 1, mean HS of the bin), "HS per query" scatter. `hs` is the
// histogram spread per query (NaN when unknown).
std::unique_ptr<Figure> make_query_figure(const MethodData& method, const RunFile& run,
                                          const std::vector<double>& hs, int count = 4,
                                          MissingImages* missing = nullptr);

}  // namespace stun::ui
