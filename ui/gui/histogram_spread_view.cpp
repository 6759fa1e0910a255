// The Histogram spread tab: the current method's uncertainty bins against
// the histogram spread of their query images (ui/charts' query figure, as
// the report draws it). A click on a query's point asks for that query.

#include <QChart>
#include <QScatterSeries>

#include <cmath>
#include <limits>
#include <memory>

#include "ui/charts/gallery.h"
#include "ui/gui/figure_view.h"
#include "ui/gui/query_selection.h"
#include "ui/gui/session.h"
#include "ui/gui/view.h"
#include "ui/gui/view_state.h"

namespace stun::ui {
namespace {

class HistogramSpreadView : public FigureView, public View {
 public:
  HistogramSpreadView() {
    setObjectName("histogram_spread_view");
    set_keep_aspect(true);
  }

  QString name() const override { return "histogram_spread"; }
  QString title() const override { return tr("Histogram spread"); }
  QWidget* widget() override { return this; }
  FigureView* figure_view() override { return this; }

  void attach(const ViewContext& c) override {
    state_ = c.state;
    selection_ = c.selection;
    connect(state_, &ViewState::detaching, this, [this] { set_figure(nullptr); });
    connect(state_, &ViewState::method_changed, this, &HistogramSpreadView::rebuild);
  }

 private:
  void rebuild() {
    const Session* shown = state_->charts();
    if (!shown || state_->method() < 0) {
      set_figure(nullptr);
      return;
    }
    const MethodData& m = shown->methods[size_t(state_->method())];
    if (!m.eval->has_uncertainty) {
      set_message(tr("%1 has no variance (Ds = 0): pick a method with an uncertainty to see "
                     "histogram spread against it.")
                      .arg(m.label));
      return;
    }
    auto fig = make_query_figure(m, shown->run, shown->hs, 4);
    if (QChart* chart = fig->chart("hs_per_bin")) {
      for (QAbstractSeries* s : chart->series()) {
        if (s->name() != "HS per query") continue;
        if (auto* scatter = qobject_cast<QScatterSeries*>(s))
          connect(scatter, &QScatterSeries::clicked, this, &HistogramSpreadView::clicked);
      }
    }
    set_figure(std::move(fig));
    mark_slice(this, *state_);
  }

  // The query of the clicked bin whose spread is nearest the click.
  void clicked(const QPointF& p) {
    const Session* shown = state_->charts();
    if (!shown || state_->method() < 0) return;
    const MethodEvaluation& e = *shown->methods[size_t(state_->method())].eval;
    const Bins& b = e.calibration.bins;
    const int64_t bin = std::lround(p.x()) - 1;
    if (bin < 0 || bin >= b.num_bins()) return;
    int64_t best = -1;
    double best_d = std::numeric_limits<double>::infinity();
    for (int64_t q : b.members[size_t(bin)]) {
      const double h = shown->hs[size_t(q)];
      if (!std::isnan(h) && std::abs(h - p.y()) < best_d) best_d = std::abs(h - p.y()), best = q;
    }
    if (best >= 0) selection_->request_current(selection_->to_whole(best));
  }

  ViewState* state_ = nullptr;
  QuerySelection* selection_ = nullptr;
};

}  // namespace

View* make_histogram_spread_view() { return new HistogramSpreadView; }

}  // namespace stun::ui
