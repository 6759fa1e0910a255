// Method against method: the toolbar's "against" box picks a second method;
// the browser gains its columns and a filter on the two top-1 outcomes, the
// pair view its top-k row, the Versus tab the scatter of the two
// uncertainties. MainWindow's members for them; the toolbar, the docks and
// the tabs are built in main_window.cpp.

#include <QChart>
#include <QComboBox>
#include <QDockWidget>
#include <QHBoxLayout>
#include <QLabel>
#include <QScatterSeries>
#include <QTableView>
#include <QVBoxLayout>

#include "core/util/error.h"
#include "ui/charts/attribute_charts.h"
#include "ui/gui/figure_view.h"
#include "ui/gui/main_window.h"
#include "ui/gui/pair_view.h"
#include "ui/gui/query_model.h"
#include "ui/gui/session.h"

namespace stun::ui {

QWidget* MainWindow::make_versus_tab() {
  versus_view_->setObjectName("versus_view");
  auto* box = new QWidget;
  box->setObjectName("versus_tab");
  versus_scale_ = new QComboBox;
  versus_scale_->setObjectName("versus_scale");
  versus_scale_->addItem(tr("uncertainty values"));
  versus_scale_->addItem(tr("uncertainty ranks (what rho correlates)"));
  versus_scale_->setToolTip(
      tr("Ranks spread a skewed uncertainty (STUN's sigma^2 near 1) over the whole axis"));
  connect(versus_scale_, &QComboBox::activated, this,
          [this](int index) { set_versus_ranks(index == 1); });
  auto* top = new QHBoxLayout;
  auto* label = new QLabel(tr("current method against the 'against' method; axes:"));
  label->setToolTip(tr("Choose the second method in the toolbar's 'against' box"));
  top->addWidget(label);
  top->addWidget(versus_scale_);
  top->addStretch(1);
  auto* layout = new QVBoxLayout(box);
  layout->setContentsMargins(4, 4, 4, 4);
  layout->addLayout(top);
  layout->addWidget(versus_view_, 1);
  return box;
}

void MainWindow::set_versus_ranks(bool ranks) {
  versus_ranks_ = ranks;
  {
    const QSignalBlocker block(versus_scale_);
    versus_scale_->setCurrentIndex(ranks ? 1 : 0);
  }
  rebuild_versus_view();
}

void MainWindow::fill_second_box() {
  const QSignalBlocker block(second_box_);
  second_box_->clear();
  second_box_->addItem(tr("(no second method)"));
  if (!session_) {
    second_box_->setEnabled(false);
    return;
  }
  for (const MethodData& m : session_->methods) second_box_->addItem(m.name);
  second_box_->setEnabled(session_->methods.size() > 1);
  second_box_->setCurrentIndex(session_->method_index(second_name_) + 1);
}

void MainWindow::set_second_method(int method) {
  if (!session_) return;
  if (method < -1 || method >= int(session_->methods.size())) method = -1;
  second_name_ = method >= 0 ? session_->methods[size_t(method)].name : QString();
  {
    const QSignalBlocker block(second_box_);
    second_box_->setCurrentIndex(method + 1);
  }
  if (method < 0) agreement_ = -1;
  const int64_t current = current_query();
  apply_second();
  set_current_query(current >= 0 ? current : 0);
}

void MainWindow::apply_second() {
  second_ = session_ && method_ >= 0 ? session_->method_index(second_name_) : -1;
  model_->set_second(second_);
  size_attribute_columns();
  const bool had_row = pair_->second() >= 0;
  pair_->set_second(second_);
  // Room for the pair view's second row when it appears.
  if (second_ >= 0 && !had_row) {
    if (auto* dock = qobject_cast<QDockWidget*>(pair_->parentWidget()))
      resizeDocks({dock}, {std::max(dock->height(), pair_->preferred_height())}, Qt::Vertical);
  }
  comparison_ = {};
  if (second_ >= 0) {
    try {
      comparison_ = compare_methods(*session_->methods[size_t(method_)].eval,
                                    *session_->methods[size_t(second_)].eval);
    } catch (const StunError&) {
      second_ = -1;  // not evaluated on the same queries: nothing to compare
    }
  }
  if (second_ < 0) agreement_ = -1;
  {
    const QSignalBlocker block(agreement_box_);
    agreement_box_->clear();
    agreement_box_->addItem(tr("all outcomes"), -1);
    if (second_ >= 0) {
      const std::string a = session_->methods[size_t(method_)].name.toStdString();
      const std::string b = session_->methods[size_t(second_)].name.toStdString();
      for (int g = 0; g < kNumAgreements; ++g)
        agreement_box_->addItem(QString::fromStdString(agreement_label(Agreement(g), a, b)) +
                                    QString(" (%1)").arg(comparison_.counts[size_t(g)]),
                                g);
    }
    agreement_box_->setEnabled(second_ >= 0);
    agreement_box_->setCurrentIndex(std::max(0, agreement_box_->findData(agreement_)));
  }
  proxy_->set_agreement(agreement_ >= 0 ? agreement_mask(comparison_, Agreement(agreement_))
                                        : std::vector<char>{});
  update_browser_status(proxy_->filter_active() ? tr("filtered") : QString());
  rebuild_versus_view();
}

bool MainWindow::set_agreement_filter(int agreement) {
  if (!session_ || agreement >= kNumAgreements) return false;
  if (agreement >= 0 && second_ < 0) return false;
  const int64_t current = current_query();
  agreement_ = std::max(-1, agreement);
  {
    const QSignalBlocker block(agreement_box_);
    agreement_box_->setCurrentIndex(std::max(0, agreement_box_->findData(agreement_)));
  }
  proxy_->set_agreement(agreement_ >= 0 ? agreement_mask(comparison_, Agreement(agreement_))
                                        : std::vector<char>{});
  update_browser_status(proxy_->filter_active() ? tr("filtered") : QString());
  // Stay on the current query when it passes, else go to the first that does.
  const QModelIndex i = proxy_->mapFromSource(model_->index(int(std::max<int64_t>(current, 0)), 0));
  if (i.isValid())
    set_current_query(current);
  else if (proxy_->rowCount() > 0)
    step_query(0);
  return true;
}

void MainWindow::rebuild_versus_view() {
  versus_points_.clear();
  if (!session_ || method_ < 0) {
    versus_view_->set_figure(nullptr);
    return;
  }
  const Session& shown = charts();
  const MethodData& a = shown.methods[size_t(method_)];
  if (second_ < 0) {
    versus_view_->set_message(
        tr("Choose a second method in the toolbar's 'against' box to see %1's uncertainty "
           "against it, query by query, and to filter the browser on where the two differ.")
            .arg(a.name));
    return;
  }
  const MethodData& b = shown.methods[size_t(second_)];
  // The charts' comparison: over the slice when there is one.
  MethodComparison sliced;
  if (session_->slice) {
    try {
      sliced = compare_methods(*a.eval, *b.eval);
    } catch (const StunError& e) {
      versus_view_->set_message(QString::fromUtf8(e.what()));
      return;
    }
  }
  const MethodComparison& cmp = session_->slice ? sliced : comparison_;
  const auto& n = cmp.counts;
  const QString counts = tr("both right %1, %2 right and %3 wrong %4, %2 wrong and %3 right %5, "
                            "both wrong %6")
                             .arg(n[0])
                             .arg(a.name, b.name)
                             .arg(n[1])
                             .arg(n[2])
                             .arg(n[3]);
  if (!cmp.both_uncertain) {
    const QString which = a.eval->has_uncertainty ? b.name : a.name;
    versus_view_->set_message(
        tr("%1 has no uncertainty, so there is no scatter of one uncertainty against the other. "
           "Top-1 outcomes over the evaluated queries: %2.")
            .arg(which, counts));
    return;
  }
  for (int64_t q : cmp.queries) versus_points_.queries.push_back(to_whole(q));
  std::tie(versus_points_.x, versus_points_.y) = versus_points(cmp, versus_ranks_);
  // Redrawn in place when the tab shows one already: making the chart's
  // markers again would cost about 100 ms at Pittsburgh30k size.
  if (Figure* figure = versus_view_->figure(); figure && figure->chart("versus_scatter")) {
    update_versus_figure(*figure, a, b, cmp, versus_ranks_);
    versus_view_->refit();
    mark_slice(versus_view_);
    return;
  }
  auto fig = make_versus_figure(a, b, cmp, versus_ranks_);
  if (QChart* c = fig->chart("versus_scatter")) {
    for (QAbstractSeries* s : c->series()) {
      if (auto* sc = qobject_cast<QScatterSeries*>(s)) {
        connect(sc, &QScatterSeries::clicked, this, [this](const QPointF& p) {
          const int64_t q = versus_points_.pick(p);
          if (q >= 0) set_current_query(q);
        });
      }
    }
  }
  versus_view_->set_figure(std::move(fig));
  mark_slice(versus_view_);
}

}  // namespace stun::ui
