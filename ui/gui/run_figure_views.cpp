// The views of one figure over every method the charts show: the
// precision-recall curves, the query cleaning curves and the top-1 decision
// curves. Each is drawn again when the session (its methods, its slice)
// changes.

#include <functional>
#include <memory>
#include <utility>

#include "ui/charts/curve_charts.h"
#include "ui/charts/method_data.h"
#include "ui/gui/figure_view.h"
#include "ui/gui/session.h"
#include "ui/gui/view.h"
#include "ui/gui/view_state.h"

namespace stun::ui {
namespace {

// Builds the figure of `methods`, or returns the message shown instead.
using RunFigureBuilder = std::function<std::unique_ptr<Figure>(
    const std::vector<MethodData>& methods, QString& message)>;

class RunFigureView : public FigureView, public View {
 public:
  RunFigureView(QString name, QString title, RunFigureBuilder build)
      : name_(std::move(name)), title_(std::move(title)), build_(std::move(build)) {
    setObjectName(name_ + "_view");
  }

  QString name() const override { return name_; }
  QString title() const override { return title_; }
  QWidget* widget() override { return this; }
  FigureView* figure_view() override { return this; }

  void attach(const ViewContext& c) override {
    state_ = c.state;
    connect(state_, &ViewState::detaching, this, [this] { set_figure(nullptr); });
    connect(state_, &ViewState::session_changed, this, &RunFigureView::rebuild);
  }

 private:
  void rebuild() {
    const Session* shown = state_->charts();
    if (!shown) {
      set_figure(nullptr);
      return;
    }
    QString message;
    std::unique_ptr<Figure> fig = build_(shown->methods, message);
    if (!fig) {
      set_message(message);
      return;
    }
    set_figure(std::move(fig));
    mark_slice(this, *state_);
  }

  QString name_, title_;
  RunFigureBuilder build_;
  ViewState* state_ = nullptr;
};

}  // namespace

View* make_precision_recall_view() {
  return new RunFigureView(
      "precision_recall", QObject::tr("Precision-recall"),
      [](const std::vector<MethodData>& methods, QString&) { return make_pr_figure(methods); });
}

View* make_cleaning_view() {
  return new RunFigureView(
      "cleaning", QObject::tr("Query cleaning"),
      [](const std::vector<MethodData>& methods, QString& message) {
        const std::vector<MethodData> u = with_uncertainty(methods);
        if (u.empty()) {
          message =
              QObject::tr("No method in this run has an uncertainty: no query cleaning curve.");
          return std::unique_ptr<Figure>();
        }
        return make_cleaning_figure(u);
      });
}

View* make_decision_view() {
  return new RunFigureView(
      "decision", QObject::tr("Top-1 decision"),
      [](const std::vector<MethodData>& methods, QString& message) {
        const std::vector<MethodData> u = with_uncertainty(methods);
        if (u.empty()) {
          message = QObject::tr(
              "No method in this run has an uncertainty: no top-1 decision curve. Turn on a "
              "method's derived uncertainties in the Methods menu.");
          return std::unique_ptr<Figure>();
        }
        return make_decision_figure(u);
      });
}

}  // namespace stun::ui
