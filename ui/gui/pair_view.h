#pragma once
// The pair view: the current query and its top-k matches side by side, with
// the paper's borders (query purple, correct green, wrong red) and each
// match's descriptor distance, metres to the query and uncertainty.
// Double-click opens an image at full resolution; arrow keys ask for the
// previous / next query of the browser's (filtered) list. With a second
// method to compare against, its top-k row is shown under the first.

#include <QColor>
#include <QImage>
#include <QList>
#include <QString>
#include <QWidget>

#include "ui/gui/view.h"

QT_BEGIN_NAMESPACE
class QDialog;
class QHBoxLayout;
class QLabel;
class QSpinBox;
QT_END_NAMESPACE

namespace stun::ui {

class ImageCache;
class MatchWindow;
class QuerySelection;
struct Session;

// Opens `path` at full resolution in a non-modal window (scrolling when it
// is larger than the screen) and returns it; a message and null when the
// file is missing or cannot be decoded.
QDialog* show_full_image(QWidget* parent, const QString& path);

// One image with a coloured border and a caption; a marked placeholder
// while the image loads or when it is missing.
class PairTile : public QWidget {
  Q_OBJECT
 public:
  PairTile(QString path, QColor border, QString caption, QWidget* parent = nullptr);

  const QString& path() const { return path_; }
  QColor border() const { return border_; }
  const QString& caption() const { return caption_; }
  void set_image(const QImage& image);
  void set_missing();
  bool missing() const { return missing_; }
  bool has_image() const { return !image_.isNull(); }

  static constexpr int kBorder = 6;

  QSize sizeHint() const override;

 Q_SIGNALS:
  void open_full(const QString& path);

 protected:
  void paintEvent(QPaintEvent*) override;
  void mouseDoubleClickEvent(QMouseEvent*) override;

 private:
  QString path_;
  QColor border_;
  QString caption_;
  QImage image_;
  bool missing_ = false;
};

class PairView : public QWidget, public View {
  Q_OBJECT
 public:
  // Images come from `cache` (null: the window's, given at attach()).
  explicit PairView(ImageCache* cache = nullptr, QWidget* parent = nullptr);

  // View: a dock under the tabs showing the window's current query with
  // the current (and the compared) method's matches; its k is the window's
  // (ViewState::k), its arrows step through the browser, its Export button
  // asks the window to export the selected queries' matches.
  QString name() const override { return "pair_view"; }
  QString title() const override { return tr("Query and top-k matches"); }
  Place place() const override { return Place::BottomDock; }
  QWidget* widget() override { return this; }
  void attach(const ViewContext& context) override;
  void save_settings(QSettings& settings) const override;
  void restore_settings(const QSettings& settings) override;

  // Shows queries of `method` (index into session->methods); null clears.
  void set_session(const Session* session, int method);
  void set_method(int method);
  // The method compared against (-1 none, or the same as the first: one row).
  void set_second(int method);
  int second() const { return second_; }
  // The height that shows every row without scrolling (the dock is resized
  // to it when the second row appears; the minimum stays one row).
  int preferred_height() const;
  // Shows the current query of `selection` (the window's one selection;
  // null: none) whenever it changes.
  void observe(const QuerySelection* selection);
  // The query shown (-1: none).
  void set_query(int64_t query);
  int64_t query() const { return query_; }
  void set_k(int k);
  int k() const;

  // The tiles shown: the query first, then the matches by rank.
  const QList<PairTile*>& tiles() const { return tiles_; }
  // The second method's matches by rank (empty without a second method).
  const QList<PairTile*>& second_tiles() const { return second_tiles_; }
  // The "Matches..." button: the match window of the current query and its
  // match of this rank (null, with a message, when no query is shown).
  MatchWindow* open_matches(int rank = 1);

 Q_SIGNALS:
  // The Export button: write the selected queries' matches (MainWindow
  // asks for the folder, as File > Export the selected queries' matches).
  void export_requested();
  // -1 previous, +1 next query in the browser's order.
  void step(int delta);
  // The number of matches shown changed (the database browser follows it).
  void k_changed(int k);
  // The session shown is about to change (match windows close).
  void session_going();

 protected:
  void keyPressEvent(QKeyEvent* event) override;

 private:
  void rebuild();
  void image_arrived(const QString& path);
  void image_failed(const QString& path);
  void show_full(const QString& path);

  ImageCache* cache_;
  const QuerySelection* selection_ = nullptr;
  const Session* session_ = nullptr;
  int method_ = -1;
  int second_ = -1;
  int64_t query_ = -1;
  QSpinBox* k_;
  QLabel* header_;
  QHBoxLayout* row_;
  QHBoxLayout* second_row_;
  QLabel* second_label_;  // the second row's first cell: its method, u, outcome
  QWidget* scroll_;
  QList<PairTile*> tiles_, second_tiles_;
};

}  // namespace stun::ui
