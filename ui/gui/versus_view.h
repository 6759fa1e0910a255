#pragma once
// The Versus tab: the current method's uncertainty against the compared
// method's (the toolbar's "against" box), query by query and coloured by
// the two top-1 outcomes, on their values or their ranks. A click on a
// point asks for its query.

#include <QWidget>

#include "ui/gui/scatter_picker.h"
#include "ui/gui/view.h"

QT_BEGIN_NAMESPACE
class QComboBox;
QT_END_NAMESPACE

namespace stun::ui {

class VersusView : public QWidget, public View {
  Q_OBJECT
 public:
  VersusView();

  QString name() const override { return "versus"; }
  QString title() const override { return tr("Versus"); }
  QWidget* widget() override { return this; }
  FigureView* figure_view() override { return figure_; }
  void attach(const ViewContext& context) override;

  // The axes: the uncertainties themselves or their ranks.
  void set_ranks(bool ranks);
  bool ranks() const { return ranks_; }

 private:
  void rebuild();

  ViewState* state_ = nullptr;
  QuerySelection* selection_ = nullptr;
  QComboBox* scale_;
  FigureView* figure_;
  ScatterPicker points_;
  bool ranks_ = false;
};

}  // namespace stun::ui
