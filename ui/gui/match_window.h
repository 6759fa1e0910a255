#pragma once
// The match window (the pair view's "Matches..." button): the current query
// beside one of its matches with the local-feature matches drawn between
// them (ui/charts/match_figure.h): the fit's inliers as lines, the rejected
// matches faint (a toggle), the counts in the caption; the match's rank can
// be changed, and the figure exports as PNG. The settings are those of the
// run's stored verification of the method (or its base), else stun verify's
// defaults.

#include <QDialog>
#include <QImage>

#include <cstdint>

#include "ui/charts/match_figure.h"

QT_BEGIN_NAMESPACE
class QCheckBox;
class QLabel;
class QSpinBox;
QT_END_NAMESPACE

namespace stun::ui {

struct Session;

class MatchWindow : public QDialog {
  Q_OBJECT
 public:
  MatchWindow(const Session& session, int method, int64_t query, int rank,
              QWidget* parent = nullptr);

  const MatchPair& pair() const { return pair_; }
  const QImage& figure() const { return figure_; }
  int rank() const;
  // The inlier count the run file stores for this pair (-1: none stored).
  int64_t stored_inliers() const { return stored_; }
  void set_rank(int rank);
  void set_show_rejected(bool on);
  // Writes the figure as PNG (atomically); a dialog on failure.
  bool export_png(const QString& path);

 private:
  void compute();
  void redraw();

  const Session& session_;
  int method_;
  int64_t query_;
  FeatureOptions features_;
  MatchOptions matching_;
  MatchPair pair_;
  QImage figure_;
  int64_t stored_ = -1;
  QSpinBox* rank_;
  QCheckBox* rejected_;
  QLabel* image_;
  QLabel* settings_;
};

}  // namespace stun::ui
