#include "ui/gui/attributes_view.h"

#include <QComboBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QVBoxLayout>

#include <cmath>

#include "core/jobs/nuisance_analysis.h"
#include "ui/charts/attribute_charts.h"
#include "ui/charts/style.h"
#include "ui/gui/figure_view.h"
#include "ui/gui/query_selection.h"
#include "ui/gui/session.h"
#include "ui/gui/view_state.h"

namespace stun::ui {

AttributesView::AttributesView() : box_(new QComboBox), figure_(new FigureView) {
  setObjectName("attribute_tab");
  box_->setObjectName("attribute_box");
  box_->setSizeAdjustPolicy(QComboBox::AdjustToContents);
  figure_->setObjectName("attribute_view");
  auto* top = new QHBoxLayout;
  top->addWidget(new QLabel(tr("uncertainty of the current method against the query attribute")));
  top->addWidget(box_);
  top->addStretch(1);
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(4, 4, 4, 4);
  layout->addLayout(top);
  layout->addWidget(figure_, 1);
  connect(box_, &QComboBox::currentTextChanged, this, &AttributesView::rebuild);
}

void AttributesView::attach(const ViewContext& c) {
  state_ = c.state;
  selection_ = c.selection;
  connect(state_, &ViewState::detaching, this, [this] {
    points_.clear();
    figure_->set_figure(nullptr);
  });
  connect(state_, &ViewState::session_changed, this, &AttributesView::fill_box);
  connect(state_, &ViewState::method_changed, this, &AttributesView::rebuild);
}

void AttributesView::fill_box() {
  const QSignalBlocker block(box_);
  const QVariant keep = box_->currentData();  // the attribute's name; the text shows it
  box_->clear();
  const Session* session = state_->session();
  if (!session) return;
  for (const Attribute& a : session->run.dataset.q_attributes)
    if (!a.is_text()) box_->addItem(shown_text(a.name), QString::fromStdString(a.name));
  if (const int kept = box_->findData(keep); kept >= 0) {
    box_->setCurrentIndex(kept);
    return;
  }
  // Else the attribute the first uncertainty follows most closely.
  const AttributeCorrelations& c = session->correlations;
  double best = -1;
  for (size_t i = 0; !c.rows.empty() && i < c.attributes.size(); ++i) {
    const double r = std::fabs(c.rows.front().rho[i]);
    const int index = box_->findData(QString::fromStdString(c.attributes[i]));
    if (std::isfinite(r) && r > best && index >= 0) {
      best = r;
      box_->setCurrentIndex(index);
    }
  }
}

void AttributesView::rebuild() {
  points_.clear();
  const Session* shown = state_ ? state_->charts() : nullptr;
  if (!shown || state_->method() < 0) {
    figure_->set_figure(nullptr);
    return;
  }
  const MethodData& m = shown->methods[size_t(state_->method())];
  const Attribute* a =
      find_attribute(shown->run.dataset.q_attributes, box_->currentData().toString().toStdString());
  if (!a) {
    figure_->set_message(
        tr("This run has no number attributes of its queries. MSLS runs have night and "
           "control_panel, the synthetic city's its nuisance ground truth."));
    return;
  }
  if (!m.eval->has_uncertainty) {
    figure_->set_message(tr("%1 has no uncertainty: pick a method with one to see it "
                            "against %2.")
                             .arg(m.label, box_->currentText()));
    return;
  }
  const AttributeScatter s = attribute_scatter(*m.eval, *a);
  for (int64_t q : s.queries) points_.queries.push_back(selection_->to_whole(q));
  points_.x = s.x;
  points_.y = s.u;
  auto fig = make_attribute_figure(m, *a);
  ask_for_clicked_queries(*fig, "attribute_scatter", points_, selection_, this);
  figure_->set_figure(std::move(fig));
  mark_slice(figure_, *state_);
}

View* make_attributes_view() { return new AttributesView; }

}  // namespace stun::ui
