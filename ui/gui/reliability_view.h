#pragma once
// The interactive reliability diagram: the chart of ui/charts re-binned live
// (bin count, zoomed or equal-mass bins) for the chosen metric, a tooltip
// per bin (range, count, value, target, gap), and a click on a bin that
// selects its queries.

#include <QString>
#include <QWidget>

#include <vector>

#include "core/eval/binning.h"
#include "core/eval/evaluation.h"
#include "core/eval/recognition.h"
#include "ui/charts/method_data.h"

QT_BEGIN_NAMESPACE
class QComboBox;
class QLabel;
class QSpinBox;
QT_END_NAMESPACE

namespace stun::ui {

class FigureView;
struct Session;

class ReliabilityView : public QWidget {
  Q_OBJECT
 public:
  explicit ReliabilityView(QWidget* parent = nullptr);

  void set_session(const Session* session);
  void set_metric(const MetricSpec& metric);
  void set_num_bins(int bins);
  void set_binning(BinningKind kind);
  int num_bins() const;
  BinningKind binning() const;

  // The re-binned evaluation of session method `method` (null when it has no
  // uncertainty); its calibration.bins are the bins on screen.
  const MethodEvaluation* binned(int method) const;
  // Bin index of each query for session method `method` (-1: none).
  std::vector<int64_t> bin_of_query(int method) const;
  // Tooltip text of bin `bin` of session method `method`.
  QString bin_text(int method, int bin) const;
  FigureView* view() const { return view_; }

 public Q_SLOTS:
  // What a click on a bin does: emits bin_selected with its queries.
  void select_bin(int method, int bin);

 Q_SIGNALS:
  void bin_selected(int method, int bin, const std::vector<int64_t>& queries);
  // The bins changed (count, variant or metric).
  void bins_changed();

 private:
  void rebuild();

  const Session* session_ = nullptr;
  MetricSpec metric_;
  QSpinBox* bins_;
  QComboBox* kind_;
  QLabel* status_;
  FigureView* view_;
  std::vector<MethodEvaluation> binned_;  // per uncertain method
  std::vector<int> session_index_;        // session method of each entry of binned_
};

}  // namespace stun::ui
