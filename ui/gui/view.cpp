#include "ui/gui/view.h"

#include <QChart>
#include <QScatterSeries>
#include <QWidget>

#include "ui/charts/figure.h"
#include "ui/gui/figure_view.h"
#include "ui/gui/query_selection.h"
#include "ui/gui/scatter_picker.h"
#include "ui/gui/view_state.h"

namespace stun::ui {

QImage View::screenshot() { return widget()->grab().toImage(); }

void mark_slice(FigureView* view, const ViewState& state) {
  const QString label = state.slice_label();
  Figure* f = view->figure();
  if (label.isEmpty() || !f) return;
  f->set_title((f->title().isEmpty() ? f->name() : f->title()) +
               QObject::tr(" - slice %1").arg(label));
  view->refit();
}

void ask_for_clicked_queries(Figure& figure, const char* chart, const ScatterPicker& picker,
                             QuerySelection* selection, QObject* context) {
  QChart* c = figure.chart(chart);
  if (!c) return;
  for (QAbstractSeries* s : c->series()) {
    if (auto* scatter = qobject_cast<QScatterSeries*>(s)) {
      QObject::connect(scatter, &QScatterSeries::clicked, context,
                       [&picker, selection](const QPointF& p) {
                         const int64_t q = picker.pick(p);
                         if (q >= 0) selection->request_current(q);
                       });
    }
  }
}

}  // namespace stun::ui
