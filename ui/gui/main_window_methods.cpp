// MainWindow's Methods menu: a toggle per stored method turns its derived
// (training-free) uncertainties on and off in the open session, in place.

#include <QAction>
#include <QMenu>
#include <QStatusBar>

#include <algorithm>

#include "core/util/error.h"
#include "ui/charts/style.h"
#include "ui/gui/main_window.h"
#include "ui/gui/message.h"
#include "ui/gui/session.h"

namespace stun::ui {

void MainWindow::rebuild_methods_menu() {
  if (!methods_menu_) return;
  methods_menu_->clear();
  QAction* title = methods_menu_->addAction(tr("Derived uncertainties (L2, PA, SUE) of:"));
  title->setEnabled(false);
  if (!session_) {
    methods_menu_->addAction(tr("(open a run file)"))->setEnabled(false);
    return;
  }
  const auto& on = session_->derived.bases;
  int added = 0;
  for (const MethodRecord& m : session_->run.methods) {
    if (m.is_derived()) continue;
    const QString name = QString::fromStdString(m.name);
    QAction* a = methods_menu_->addAction(shown_text(m.name));
    a->setCheckable(true);
    a->setChecked(std::find(on.begin(), on.end(), m.name) != on.end());
    a->setToolTip(tr("Adds %1:l2, %1:pa and %1:sue, training-free uncertainties of %1's ranking")
                      .arg(shown_text(m.name)));
    // Queued: the toggle rebuilds this menu, deleting the action.
    connect(
        a, &QAction::toggled, this,
        [this, name](bool checked) { set_derived_enabled(name, checked); }, Qt::QueuedConnection);
    ++added;
  }
  if (added == 0) methods_menu_->addAction(tr("(no methods)"))->setEnabled(false);
  methods_menu_->addSeparator();
  QAction* verify = methods_menu_->addAction(tr("Verify matches with local features..."));
  verify->setObjectName("methods_verify");
  verify->setToolTip(
      tr("Geometric verification of a method's top-k (SIFT or ORB, USAC MAGSAC++): adds "
         "METHOD:inliers and METHOD:rerank, as stun verify"));
  connect(verify, &QAction::triggered, this, &MainWindow::choose_verification,
          Qt::QueuedConnection);
  for (const VerificationRecord& v : session_->run.verification) {
    QAction* info = methods_menu_->addAction(tr("  %1: top-%2 verified (%3)")
                                                 .arg(shown_text(v.method))
                                                 .arg(v.inliers.cols)
                                                 .arg(shown_text(v.features)));
    info->setEnabled(false);
  }
}

bool MainWindow::set_derived_enabled(const QString& base, bool on) {
  if (!session_) return false;
  const std::string b = base.toStdString();
  const MethodRecord* rec = session_->run.find_method(b);
  if (!rec || rec->is_derived()) return false;
  std::vector<std::string> bases = session_->derived.bases;
  const auto it = std::find(bases.begin(), bases.end(), b);
  if (on == (it != bases.end())) return true;
  if (on) {
    // In run order, so a base's derived methods keep their place.
    bases.push_back(b);
    std::vector<std::string> ordered;
    for (const MethodRecord& m : session_->run.methods)
      if (!m.is_derived() && std::find(bases.begin(), bases.end(), m.name) != bases.end())
        ordered.push_back(m.name);
    bases = ordered;
  } else {
    bases.erase(it);
  }
  const QString method_name = method_ >= 0 ? session_->methods[size_t(method_)].name : QString();
  const int64_t query = current_query();
  detach_views();
  try {
    set_derived_bases(*session_, bases);
  } catch (const StunError& e) {
    show_message(this, MessageKind::Error, tr("Cannot derive uncertainties"),
                 QString::fromStdString(e.what()));
  }
  int keep = session_->method_index(method_name);
  attach_views(keep);
  rebuild_methods_menu();
  if (query >= 0) set_current_query(query);
  if (on && !session_->derived_notes.empty()) {
    statusBar()->showMessage(shown_text(session_->derived_notes.front()), 8000);
  }
  return true;
}

QStringList MainWindow::derived_bases() const {
  QStringList out;
  if (session_)
    for (const auto& b : session_->derived.bases) out << QString::fromStdString(b);
  return out;
}

}  // namespace stun::ui
