#include "ui/gui/reliability_view.h"

#include <QBarSeries>
#include <QBarSet>
#include <QChart>
#include <QCheckBox>
#include <QComboBox>
#include <QCursor>
#include <QHBoxLayout>
#include <QLabel>
#include <QLineSeries>
#include <QSettings>
#include <QSpinBox>
#include <QToolTip>
#include <QVBoxLayout>

#include <cmath>

#include "ui/charts/calibration_charts.h"
#include "ui/gui/figure_view.h"
#include "ui/gui/query_selection.h"
#include "ui/gui/session.h"
#include "ui/gui/view_state.h"

namespace stun::ui {

ReliabilityView::ReliabilityView(QWidget* parent)
    : QWidget(parent),
      bins_(new QSpinBox),
      kind_(new QComboBox),
      overlay_box_(new QCheckBox(tr("overlay on the whole set"))),
      status_(new QLabel),
      view_(new FigureView) {
  bins_->setRange(2, 50);
  bins_->setValue(10);
  bins_->setToolTip(tr("Number of uncertainty bins (the paper uses 10: M = 11 edges)"));
  kind_->addItem(tr("zoomed (STUN)"), int(BinningKind::Zoomed));
  kind_->addItem(tr("equal-mass"), int(BinningKind::EqualMass));
  kind_->setToolTip(
      tr("Zoomed: the released evaluation's bins (the headline). Equal-mass: bins of equal "
         "query count (a labelled variant)."));
  auto* controls = new QHBoxLayout;
  controls->addWidget(new QLabel(tr("bins:")));
  controls->addWidget(bins_);
  controls->addSpacing(12);
  controls->addWidget(new QLabel(tr("binning:")));
  controls->addWidget(kind_);
  controls->addSpacing(12);
  overlay_box_->setObjectName("reliability_overlay");
  overlay_box_->setEnabled(false);
  overlay_box_->setToolTip(
      tr("With a slice (the toolbar's slice box): draw the whole set's "
         "lines and the slice's over them"));
  controls->addWidget(overlay_box_);
  controls->addSpacing(12);
  controls->addWidget(status_, 1);
  status_->setText(tr("hover a bin for its numbers; click it to select its queries"));
  status_->setSizePolicy(QSizePolicy::Ignored, QSizePolicy::Preferred);  // never widens the tab
  status_->setObjectName("reliability_status");  // styled by resources/style/stun.qss
  auto* layout = new QVBoxLayout(this);
  layout->addLayout(controls);
  layout->addWidget(view_, 1);
  connect(bins_, &QSpinBox::valueChanged, this, [this] { rebuild(); });
  connect(kind_, &QComboBox::currentIndexChanged, this, [this] { rebuild(); });
  connect(overlay_box_, &QCheckBox::toggled, this, &ReliabilityView::set_overlay);
}

const Session* ReliabilityView::primary() const { return slice_alone() ? slice_ : session_; }

void ReliabilityView::attach(const ViewContext& c) {
  ViewState* state = c.state;
  QuerySelection* selection = c.selection;
  connect(state, &ViewState::detaching, this, [this] {
    set_slice(nullptr, nullptr, {});
    set_session(nullptr);
  });
  connect(state, &ViewState::session_changed, this, [this, state] {
    const Session* s = state->session();
    set_session(s);
    if (s) set_slice(s->slice.get(), &s->slice_queries, state->slice_label());
  });
  auto publish = [this, state] {
    state->set_query_bins(bin_of_query(state->method()), num_bins(), binning());
  };
  connect(state, &ViewState::method_changed, this, publish);
  connect(this, &ReliabilityView::bins_changed, state, publish);
  connect(state, &ViewState::metric_changed, this, [this, state] { set_metric(state->metric()); });
  connect(this, &ReliabilityView::bin_selected, state,
          [state, selection](int method, int, const std::vector<int64_t>& queries) {
            if (method != state->method()) emit state->method_requested(method);
            selection->request_queries(queries);
          });
}

void ReliabilityView::save_settings(QSettings& settings) const {
  settings.setValue("bins", num_bins());
  settings.setValue("binning", int(binning()));
}

void ReliabilityView::restore_settings(const QSettings& settings) {
  set_num_bins(settings.value("bins", 10).toInt());
  set_binning(BinningKind(settings.value("binning", 0).toInt()));
}

View* make_reliability_view() { return new ReliabilityView; }

void ReliabilityView::set_slice(const Session* slice, const std::vector<int64_t>* slice_queries,
                                const QString& label) {
  slice_ = slice_queries ? slice : nullptr;
  slice_queries_ = slice_ ? slice_queries : nullptr;
  slice_label_ = slice_ ? label : QString();
  overlay_box_->setEnabled(slice_ != nullptr);
  rebuild();
}

void ReliabilityView::set_overlay(bool on) {
  overlay_ = on;
  {
    const QSignalBlocker block(overlay_box_);
    overlay_box_->setChecked(on);
  }
  rebuild();
}

void ReliabilityView::set_session(const Session* session) {
  session_ = session;
  rebuild();
}

void ReliabilityView::set_metric(const MetricSpec& metric) {
  metric_ = metric;
  rebuild();
}

void ReliabilityView::set_num_bins(int bins) { bins_->setValue(bins); }
void ReliabilityView::set_binning(BinningKind kind) {
  kind_->setCurrentIndex(kind_->findData(int(kind)));
}
int ReliabilityView::num_bins() const { return bins_->value(); }
BinningKind ReliabilityView::binning() const { return BinningKind(kind_->currentData().toInt()); }

const MethodEvaluation* ReliabilityView::binned(int method) const {
  for (size_t i = 0; i < session_index_.size(); ++i) {
    if (session_index_[i] == method) return &binned_[i];
  }
  return nullptr;
}

std::vector<int64_t> ReliabilityView::bin_of_query(int method) const {
  const MethodEvaluation* e = binned(method);
  if (!e) return {};
  std::vector<int64_t> bins = stun::bin_of_query(e->calibration.bins, e->num_queries);
  if (!slice_alone()) return bins;
  // The slice's query i is the whole set's slice_queries[i].
  std::vector<int64_t> whole(size_t(session_->run.dataset.num_queries()), -1);
  for (size_t i = 0; i < bins.size() && i < slice_queries_->size(); ++i)
    whole[size_t((*slice_queries_)[i])] = bins[i];
  return whole;
}

QString ReliabilityView::bin_text(int method, int bin) const {
  const MethodEvaluation* e = binned(method);
  if (!e || bin < 0 || bin >= e->calibration.bins.num_bins()) return {};
  const Bins& b = e->calibration.bins;
  const Calibration& c = e->calibration.metrics.front();
  const double v = c.per_bin[size_t(bin)], t = c.target[size_t(bin)];
  const QString metric = QString::fromStdString(metric_.short_name());
  QString text = tr("<b>%1</b>, bin %2 of %3<br>uncertainty %4 - %5<br>%6 queries")
                     .arg(primary()->methods[size_t(method)].label.toHtmlEscaped())
                     .arg(bin + 1)
                     .arg(b.num_bins())
                     .arg(b.edges[size_t(bin)], 0, 'g', 7)
                     .arg(b.edges[size_t(bin) + 1], 0, 'g', 7)
                     .arg(b.members[size_t(bin)].size());
  if (std::isnan(v))
    text += tr("<br>%1: - (empty bin)<br>target %2").arg(metric).arg(t, 0, 'f', 3);
  else
    text += tr("<br>%1 = %2<br>target C = %3<br>gap = %4")
                .arg(metric)
                .arg(v, 0, 'f', 3)
                .arg(t, 0, 'f', 3)
                .arg(v - t, 0, 'f', 3);
  return text;
}

void ReliabilityView::select_bin(int method, int bin) {
  const MethodEvaluation* e = binned(method);
  if (!e || bin < 0 || bin >= e->calibration.bins.num_bins()) return;
  std::vector<int64_t> members = e->calibration.bins.members[size_t(bin)];
  if (slice_alone())
    for (int64_t& q : members) q = (*slice_queries_)[size_t(q)];
  status_->setText(tr("selected bin %1 of %2: %3 queries")
                       .arg(bin + 1)
                       .arg(primary()->methods[size_t(method)].label)
                       .arg(members.size()));
  emit bin_selected(method, bin, members);
}

void ReliabilityView::rebuild() {
  binned_.clear();
  session_index_.clear();
  overlaid_.clear();
  if (!session_) {
    view_->set_figure(nullptr);
    return;
  }
  const Session* p = primary();
  for (size_t i = 0; i < p->methods.size(); ++i) {
    const MethodData& m = p->methods[i];
    if (!m.eval->has_uncertainty) continue;
    binned_.push_back(rebinned(*p, m, binning(), num_bins(), metric_));
    session_index_.push_back(int(i));
  }
  if (slice_ && overlay_) {
    for (int i : session_index_) {
      const MethodData& m = slice_->methods[size_t(i)];
      if (m.eval->has_uncertainty)
        overlaid_.push_back(rebinned(*slice_, m, binning(), num_bins(), metric_));
    }
  }
  if (binned_.empty()) {
    view_->set_message(
        tr("No method in this run has a variance (Ds = 0): there is no reliability diagram."));
    emit bins_changed();
    return;
  }
  std::vector<MethodData> shown;
  for (size_t i = 0; i < binned_.size(); ++i) {
    MethodData m = p->methods[size_t(session_index_[i])];
    m.eval = &binned_[i];
    shown.push_back(m);
  }
  // The slice over the whole set: each method again, lighter, its name marked.
  for (size_t i = 0; i < overlaid_.size(); ++i) {
    MethodData m = slice_->methods[size_t(session_index_[i])];
    m.eval = &overlaid_[i];
    m.label += tr(" | slice");
    // Halfway to white (lighter() leaves black black).
    const QColor c = m.colour;
    m.colour = QColor((c.red() + 255) / 2, (c.green() + 255) / 2, (c.blue() + 255) / 2);
    shown.push_back(m);
  }
  auto fig = make_reliability_figure(shown, metric_);
  if (slice_)
    fig->set_title(
        fig->title() +
        (overlay_ ? tr(" - whole set, and the slice %1") : tr(" - slice %1")).arg(slice_label_));
  QChart* chart = fig->chart("reliability");
  // Interaction: the bar set of method i and its line share the method.
  for (QAbstractSeries* s : chart->series()) {
    if (auto* bars = qobject_cast<QBarSeries*>(s)) {
      for (QBarSet* set : bars->barSets()) {
        const int method = p->method_index(set->label());
        connect(set, &QBarSet::hovered, this, [this, method](bool on, int index) {
          if (on)
            QToolTip::showText(QCursor::pos(), bin_text(method, index));
          else
            QToolTip::hideText();
        });
        connect(set, &QBarSet::clicked, this,
                [this, method](int index) { select_bin(method, index); });
      }
    } else if (auto* line = qobject_cast<QLineSeries*>(s)) {
      const QString name = line->name().section(" (ECE", 0, 0);
      const int method = p->method_index(name);
      if (method < 0) continue;
      connect(line, &QLineSeries::hovered, this, [this, method](const QPointF& p, bool on) {
        if (on)
          QToolTip::showText(QCursor::pos(), bin_text(method, int(std::lround(p.x()))));
        else
          QToolTip::hideText();
      });
      connect(line, &QLineSeries::clicked, this,
              [this, method](const QPointF& p) { select_bin(method, int(std::lround(p.x()))); });
    }
  }
  view_->set_figure(std::move(fig));
  emit bins_changed();
}

}  // namespace stun::ui
