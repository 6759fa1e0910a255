// Method against method: the toolbar's "against" box picks a second method;
// the browser gains its columns and a filter on the two top-1 outcomes; the
// views follow ViewState::second (the pair view's top-k row, the Versus
// tab's scatter of the two uncertainties). MainWindow's members for them.

#include <QComboBox>
#include <QTableView>

#include "core/util/error.h"
#include "ui/gui/main_window.h"
#include "ui/gui/query_model.h"
#include "ui/gui/session.h"
#include "ui/gui/view_state.h"

namespace stun::ui {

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
  state_->set_second(apply_second());
  set_current_query(current >= 0 ? current : 0);
}

int MainWindow::apply_second() {
  second_ = session_ && method_ >= 0 ? session_->method_index(second_name_) : -1;
  model_->set_second(second_);
  size_attribute_columns();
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
  return second_;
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

}  // namespace stun::ui
