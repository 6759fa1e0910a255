// The Training tab: the training curves of the current method stored in
// the run file (/training), or a training job's curves as it runs.

#include <memory>

#include "core/io/run_file.h"
#include "ui/charts/curve_charts.h"
#include "ui/gui/figure_view.h"
#include "ui/gui/session.h"
#include "ui/gui/view.h"
#include "ui/gui/view_state.h"

namespace stun::ui {
namespace {

class TrainingView : public FigureView, public View {
 public:
  TrainingView() { setObjectName("training_view"); }

  QString name() const override { return "training"; }
  QString title() const override { return tr("Training"); }
  QWidget* widget() override { return this; }
  FigureView* figure_view() override { return this; }

  void attach(const ViewContext& c) override {
    state_ = c.state;
    connect(state_, &ViewState::detaching, this, [this] { set_figure(nullptr); });
    connect(state_, &ViewState::method_changed, this, &TrainingView::rebuild);
    connect(state_, &ViewState::training_curves, this, [this](const TrainingCurves& curves) {
      if (curves.series.empty())
        set_message(tr("Training: the curves appear after the first epoch."));
      else
        set_figure(make_training_figure(curves));
    });
  }

 private:
  // The run's curves of the current method (by name), else its first.
  void rebuild() {
    const Session* session = state_->session();
    if (!session || state_->method() < 0) {
      set_figure(nullptr);
      return;
    }
    const std::string name = session->methods[size_t(state_->method())].name.toStdString();
    const TrainingCurves* curves = nullptr;
    for (const auto& t : session->run.training)
      if (!curves || t.name == name) curves = &t;
    if (curves)
      set_figure(make_training_figure(*curves));
    else
      set_message(
          tr("This run file has no training curves (/training): they are stored by the "
             "training commands and shown here."));
  }

  ViewState* state_ = nullptr;
};

}  // namespace

View* make_training_view() { return new TrainingView; }

}  // namespace stun::ui
