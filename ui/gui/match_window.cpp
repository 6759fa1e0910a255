#include "ui/gui/match_window.h"

#include <QApplication>
#include <QCheckBox>
#include <QFileDialog>
#include <QHBoxLayout>
#include <QLabel>
#include <QPushButton>
#include <QScrollArea>
#include <QSpinBox>
#include <QVBoxLayout>

#include <algorithm>

#include "core/util/error.h"
#include "ui/charts/export.h"
#include "ui/charts/style.h"
#include "ui/gui/message.h"
#include "ui/gui/session.h"

namespace stun::ui {

MatchWindow::MatchWindow(const Session& session, int method, int64_t query, int rank,
                         QWidget* parent)
    : QDialog(parent),
      session_(session),
      method_(method),
      query_(query),
      rank_(new QSpinBox),
      rejected_(new QCheckBox(tr("show the matches the fit rejects"))),
      image_(new QLabel),
      settings_(new QLabel) {
  setWindowTitle(tr("Local-feature matches of query %1").arg(query));
  const MethodRecord& m = *session_.methods[size_t(method_)].record;
  const std::string verified = m.is_derived() ? m.base : m.name;
  if (const VerificationRecord* v = session_.run.find_verification(verified)) {
    features_ = feature_options_from(v->features);
    matching_ = match_options_from(v->matching);
  }
  settings_->setWordWrap(true);
  settings_->setText(
      tr("%1; %2").arg(shown_text(features_.describe()), shown_text(matching_.describe())));
  rank_->setObjectName("match_rank");
  rank_->setRange(1, int(std::max<int64_t>(1, m.retrieval.k())));
  rank_->setValue(std::clamp(rank, 1, rank_->maximum()));
  rank_->setToolTip(tr("Which of the query's matches, by rank"));
  rejected_->setObjectName("match_show_rejected");
  rejected_->setChecked(true);
  image_->setObjectName("match_figure");
  auto* export_button = new QPushButton(tr("Export PNG..."));
  export_button->setObjectName("match_export");
  auto* top = new QHBoxLayout;
  top->addWidget(new QLabel(tr("match rank:")));
  top->addWidget(rank_);
  top->addWidget(rejected_);
  top->addStretch(1);
  top->addWidget(export_button);
  auto* scroll = new QScrollArea;
  scroll->setWidget(image_);
  scroll->setWidgetResizable(true);
  auto* layout = new QVBoxLayout(this);
  layout->addLayout(top);
  layout->addWidget(scroll, 1);
  layout->addWidget(settings_);
  connect(rank_, &QSpinBox::valueChanged, this, [this] { compute(); });
  connect(rejected_, &QCheckBox::toggled, this, [this] { redraw(); });
  connect(export_button, &QPushButton::clicked, this, [this] {
    const QString f = QFileDialog::getSaveFileName(
        this, tr("Export the matches"),
        QString("matches_q%1_r%2.png").arg(query_).arg(this->rank()), tr("PNG images (*.png)"));
    if (!f.isEmpty()) export_png(f);
  });
  compute();
  resize(std::min(figure_.width() + 60, 1500), std::min(figure_.height() + 150, 900));
}

int MatchWindow::rank() const { return rank_->value(); }
void MatchWindow::set_rank(int rank) { rank_->setValue(rank); }
void MatchWindow::set_show_rejected(bool on) { rejected_->setChecked(on); }

void MatchWindow::compute() {
  const PlaceDataset& d = session_.run.dataset;
  const MethodRecord& m = *session_.methods[size_t(method_)].record;
  const int j = rank() - 1;
  const int64_t db = m.retrieval.preds(query_, j);
  QApplication::setOverrideCursor(Qt::WaitCursor);
  pair_ = match_pair(dataset_image_path(d.q_root, d.q_images[size_t(query_)]).string(),
                     dataset_image_path(d.db_root, d.db_images[size_t(db)]).string(), features_,
                     matching_);
  QApplication::restoreOverrideCursor();
  // The stored count of this pair: in the verified method's own ranking.
  stored_ = -1;
  const std::string verified = m.is_derived() ? m.base : m.name;
  const MethodRecord* base = session_.run.find_method(verified);
  if (const VerificationRecord* v = session_.run.find_verification(verified); v && base) {
    for (int64_t i = 0; i < v->inliers.cols; ++i)
      if (base->retrieval.preds(query_, i) == db) stored_ = v->inliers(query_, i);
  }
  redraw();
}

void MatchWindow::redraw() {
  const MethodRecord& m = *session_.methods[size_t(method_)].record;
  const int64_t db = m.retrieval.preds(query_, rank() - 1);
  const bool ok = session_.evaluated.positives.contains(query_, db);
  QString title = tr("query %1 and its match #%2 (db %3, %4) by %5")
                      .arg(query_)
                      .arg(rank())
                      .arg(db)
                      .arg(ok ? tr("right") : tr("wrong"))
                      .arg(session_.methods[size_t(method_)].label);
  if (stored_ >= 0) title += tr("; the run file stores %1 inliers").arg(stored_);
  figure_ = draw_matches(pair_, rejected_->isChecked(), title);
  image_->setPixmap(QPixmap::fromImage(figure_));
}

bool MatchWindow::export_png(const QString& path) {
  try {
    save_png(figure_, path.toStdString());
    return true;
  } catch (const StunError& e) {
    show_message(this, MessageKind::Error, tr("Export failed"), QString::fromStdString(e.what()));
    return false;
  }
}

}  // namespace stun::ui
