#pragma once
// The Attributes tab: the nuisance scatter of the current method's
// uncertainty against the query attribute chosen in its box (number
// attributes of the queries; at first the one the first uncertainty
// follows most closely). A click on a point asks for its query.

#include <QWidget>

#include "ui/gui/scatter_picker.h"
#include "ui/gui/view.h"

QT_BEGIN_NAMESPACE
class QComboBox;
QT_END_NAMESPACE

namespace stun::ui {

class AttributesView : public QWidget, public View {
  Q_OBJECT
 public:
  AttributesView();

  QString name() const override { return "attributes"; }
  QString title() const override { return tr("Attributes"); }
  QWidget* widget() override { return this; }
  FigureView* figure_view() override { return figure_; }
  void attach(const ViewContext& context) override;

  QComboBox* attribute_box() const { return box_; }

 private:
  void fill_box();
  void rebuild();

  ViewState* state_ = nullptr;
  QuerySelection* selection_ = nullptr;
  QComboBox* box_;
  FigureView* figure_;
  ScatterPicker points_;
};

}  // namespace stun::ui
