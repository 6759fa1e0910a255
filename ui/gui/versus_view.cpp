#include "ui/gui/versus_view.h"

#include <QComboBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QVBoxLayout>

#include <tuple>

#include "core/jobs/method_comparison.h"
#include "core/util/error.h"
#include "ui/charts/attribute_charts.h"
#include "ui/gui/figure_view.h"
#include "ui/gui/query_selection.h"
#include "ui/gui/session.h"
#include "ui/gui/view_state.h"

namespace stun::ui {

VersusView::VersusView() : scale_(new QComboBox), figure_(new FigureView) {
  setObjectName("versus_tab");
  figure_->setObjectName("versus_view");
  scale_->setObjectName("versus_scale");
  scale_->addItem(tr("uncertainty values"));
  scale_->addItem(tr("uncertainty ranks (what rho correlates)"));
  scale_->setToolTip(
      tr("Ranks spread a skewed uncertainty (STUN's sigma^2 near 1) over the whole axis"));
  connect(scale_, &QComboBox::activated, this, [this](int index) { set_ranks(index == 1); });
  auto* top = new QHBoxLayout;
  auto* label = new QLabel(tr("current method against the 'against' method; axes:"));
  label->setToolTip(tr("Choose the second method in the toolbar's 'against' box"));
  top->addWidget(label);
  top->addWidget(scale_);
  top->addStretch(1);
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(4, 4, 4, 4);
  layout->addLayout(top);
  layout->addWidget(figure_, 1);
}

void VersusView::attach(const ViewContext& c) {
  state_ = c.state;
  selection_ = c.selection;
  connect(state_, &ViewState::detaching, this, [this] {
    points_.clear();
    figure_->set_figure(nullptr);
  });
  // second_changed() follows every change of the current method too.
  connect(state_, &ViewState::second_changed, this, &VersusView::rebuild);
}

void VersusView::set_ranks(bool ranks) {
  ranks_ = ranks;
  {
    const QSignalBlocker block(scale_);
    scale_->setCurrentIndex(ranks ? 1 : 0);
  }
  rebuild();
}

void VersusView::rebuild() {
  points_.clear();
  const Session* shown = state_ ? state_->charts() : nullptr;
  if (!shown || state_->method() < 0) {
    figure_->set_figure(nullptr);
    return;
  }
  const MethodData& a = shown->methods[size_t(state_->method())];
  if (state_->second() < 0) {
    figure_->set_message(
        tr("Choose a second method in the toolbar's 'against' box to see %1's uncertainty "
           "against it, query by query, and to filter the browser on where the two differ.")
            .arg(a.label));
    return;
  }
  const MethodData& b = shown->methods[size_t(state_->second())];
  // Over the charts' queries: the slice's when there is one.
  MethodComparison cmp;
  try {
    cmp = compare_methods(*a.eval, *b.eval);
  } catch (const StunError& e) {
    figure_->set_message(QString::fromUtf8(e.what()));
    return;
  }
  const auto& n = cmp.counts;
  const QString counts = tr("both right %1, %2 right and %3 wrong %4, %2 wrong and %3 right %5, "
                            "both wrong %6")
                             .arg(n[0])
                             .arg(a.label, b.label)
                             .arg(n[1])
                             .arg(n[2])
                             .arg(n[3]);
  if (!cmp.both_uncertain) {
    const QString which = a.eval->has_uncertainty ? b.label : a.label;
    figure_->set_message(
        tr("%1 has no uncertainty, so there is no scatter of one uncertainty against the other. "
           "Top-1 outcomes over the evaluated queries: %2.")
            .arg(which, counts));
    return;
  }
  for (int64_t q : cmp.queries) points_.queries.push_back(selection_->to_whole(q));
  std::tie(points_.x, points_.y) = versus_points(cmp, ranks_);
  // Redrawn in place when the tab shows one already: making the chart's
  // markers again would cost about 100 ms at Pittsburgh30k size.
  if (Figure* figure = figure_->figure(); figure && figure->chart("versus_scatter")) {
    update_versus_figure(*figure, a, b, cmp, ranks_);
    figure_->refit();
    mark_slice(figure_, *state_);
    return;
  }
  auto fig = make_versus_figure(a, b, cmp, ranks_);
  ask_for_clicked_queries(*fig, "versus_scatter", points_, selection_, this);
  figure_->set_figure(std::move(fig));
  mark_slice(figure_, *state_);
}

View* make_versus_view() { return new VersusView; }

}  // namespace stun::ui
