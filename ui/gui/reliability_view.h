#pragma once
// The interactive reliability diagram: the chart of ui/charts re-binned live
// (bin count, zoomed or equal-mass bins) for the chosen metric, a tooltip
// per bin (range, count, value, target, gap), and a click on a bin that
// selects its queries. With a slice (the queries matching a condition,
// evaluated alone) it draws the slice, its title saying so, or overlays the
// slice's lines and counts on the whole set's.

#include <QString>
#include <QWidget>

#include <vector>

#include "core/eval/binning.h"
#include "core/eval/evaluation.h"
#include "core/eval/recognition.h"
#include "ui/charts/method_data.h"
#include "ui/gui/view.h"

QT_BEGIN_NAMESPACE
class QCheckBox;
class QComboBox;
class QLabel;
class QSpinBox;
QT_END_NAMESPACE

namespace stun::ui {

class FigureView;
struct Session;

class ReliabilityView : public QWidget, public View {
  Q_OBJECT
 public:
  explicit ReliabilityView(QWidget* parent = nullptr);

  // View: the session and its slice, the window's metric; it publishes the
  // current method's bins (ViewState::query_bins) and asks for a clicked
  // bin's queries (and its method). Keeps the bin count and variant.
  QString name() const override { return "reliability"; }
  QString title() const override { return tr("Reliability diagram"); }
  QWidget* widget() override { return this; }
  FigureView* figure_view() override { return view_; }
  void attach(const ViewContext& context) override;
  void save_settings(QSettings& settings) const override;
  void restore_settings(const QSettings& settings) override;

  void set_session(const Session* session);
  // The slice drawn instead of (or over) the whole set: its session, the
  // whole set's index of each of its queries, and its label ("haze > 0.3,
  // 412 of 1500 queries") for the title. Null: none.
  void set_slice(const Session* slice, const std::vector<int64_t>* slice_queries,
                 const QString& label);
  // With a slice: the whole set's lines with the slice's over them.
  void set_overlay(bool on);
  bool overlay() const { return overlay_; }
  QCheckBox* overlay_box() const { return overlay_box_; }
  void set_metric(const MetricSpec& metric);
  void set_num_bins(int bins);
  void set_binning(BinningKind kind);
  int num_bins() const;
  BinningKind binning() const;

  // The re-binned evaluation of session method `method` (null when it has no
  // uncertainty); its calibration.bins are the bins on screen, over the
  // slice's queries when the slice is drawn alone.
  const MethodEvaluation* binned(int method) const;
  // Bin index of each query of the whole set for session method `method`
  // (-1: none, or not in the slice drawn).
  std::vector<int64_t> bin_of_query(int method) const;
  // Tooltip text of bin `bin` of session method `method`.
  QString bin_text(int method, int bin) const;
  FigureView* view() const { return view_; }

 public Q_SLOTS:
  // What a click on a bin does: emits bin_selected with its queries.
  void select_bin(int method, int bin);

 Q_SIGNALS:
  // `queries` are indices into the whole set.
  void bin_selected(int method, int bin, const std::vector<int64_t>& queries);
  // The bins changed (count, variant or metric).
  void bins_changed();

 private:
  void rebuild();

  // The session the bins are clicked in: the slice drawn alone, else the whole.
  const Session* primary() const;
  bool slice_alone() const { return slice_ && !overlay_; }

  const Session* session_ = nullptr;
  const Session* slice_ = nullptr;
  const std::vector<int64_t>* slice_queries_ = nullptr;
  QString slice_label_;
  bool overlay_ = false;
  MetricSpec metric_;
  QSpinBox* bins_;
  QComboBox* kind_;
  QCheckBox* overlay_box_;
  QLabel* status_;
  FigureView* view_;
  std::vector<MethodEvaluation> binned_;    // per uncertain method of primary()
  std::vector<int> session_index_;          // its method of each entry of binned_
  std::vector<MethodEvaluation> overlaid_;  // the slice's, over the whole set's
};

}  // namespace stun::ui
