// The Accept tab: which top-1 matches to accept so that the false discovery
// rate among them is at most alpha (core/jobs/decide.h, as `stun decide`).
// An alpha control and the rule (conformal selection or one fixed
// threshold); the calibration run is the validation split beside the open
// run (val_run.h5, as `stun demo` writes it) or one the user chooses, else
// the open run's queries cross-fitted in two halves. A row per method: its
// threshold, accepted fraction, realized FDR and power; the current
// method's accepted (or rejected) queries are selected in the browser, so
// the map and the pair view show them.

#include <QComboBox>
#include <QDoubleSpinBox>
#include <QFileDialog>
#include <QFileInfo>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QPushButton>
#include <QTableWidget>
#include <QVBoxLayout>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <memory>
#include <optional>

#include "core/jobs/decide.h"
#include "core/jobs/derived_methods.h"
#include "core/util/error.h"
#include "ui/charts/style.h"
#include "ui/gui/message.h"
#include "ui/gui/query_selection.h"
#include "ui/gui/session.h"
#include "ui/gui/view.h"
#include "ui/gui/view_state.h"

namespace stun::ui {
namespace {

QString number(double v, const char* format = "%.3f") {
  if (!std::isfinite(v)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

class AcceptView : public QWidget, public View {
  Q_OBJECT
 public:
  AcceptView()
      : alpha_(new QDoubleSpinBox),
        rule_(new QComboBox),
        calibration_label_(new QLabel),
        table_(new QTableWidget),
        summary_(new QLabel) {
    setObjectName("accept");
    alpha_->setObjectName("accept_alpha");
    alpha_->setDecimals(3);
    alpha_->setRange(0.005, 0.5);
    alpha_->setSingleStep(0.01);
    alpha_->setValue(DecideOptions().alpha);
    alpha_->setToolTip(
        tr("The false discovery rate to guarantee: at most this share of the "
           "accepted top-1 matches wrong"));
    rule_->setObjectName("accept_rule");
    rule_->addItem(tr("conformal selection (Jin and Candes 2023)"), int(AcceptRule::Conformal));
    rule_->addItem(tr("one fixed threshold (learn-then-test)"), int(AcceptRule::FixedThreshold));
    rule_->setToolTip(
        tr("Conformal selection: the expected FDR is at most alpha. The fixed threshold: with "
           "probability 1 - delta (0.1) its FDR is at most alpha; a robot can use it unchanged."));
    auto* choose = new QPushButton(tr("Calibration run..."));
    choose->setObjectName("accept_choose_calibration");
    choose->setToolTip(
        tr("Another split of the same dataset (the validation split), embedded "
           "with the same models"));
    auto* show_accepted = new QPushButton(tr("Select the accepted"));
    show_accepted->setObjectName("accept_select_accepted");
    auto* show_rejected = new QPushButton(tr("Select the rejected"));
    show_rejected->setObjectName("accept_select_rejected");
    calibration_label_->setObjectName("accept_calibration");
    calibration_label_->setWordWrap(true);
    table_->setObjectName("accept_table");
    table_->setEditTriggers(QAbstractItemView::NoEditTriggers);
    table_->setSelectionBehavior(QAbstractItemView::SelectRows);
    table_->setSelectionMode(QAbstractItemView::SingleSelection);
    table_->verticalHeader()->setVisible(false);
    table_->horizontalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
    table_->setAlternatingRowColors(true);
    summary_->setObjectName("accept_summary");
    summary_->setWordWrap(true);
    summary_->setTextFormat(Qt::RichText);
    auto* top = new QHBoxLayout;
    top->addWidget(new QLabel(tr("alpha (FDR):")));
    top->addWidget(alpha_);
    top->addWidget(new QLabel(tr("rule:")));
    top->addWidget(rule_);
    top->addWidget(choose);
    top->addStretch(1);
    auto* buttons = new QHBoxLayout;
    buttons->addWidget(summary_, 1);
    buttons->addWidget(show_accepted);
    buttons->addWidget(show_rejected);
    auto* layout = new QVBoxLayout(this);
    layout->addLayout(top);
    layout->addWidget(calibration_label_);
    layout->addWidget(table_, 1);
    layout->addLayout(buttons);
    connect(alpha_, &QDoubleSpinBox::valueChanged, this, [this] { recompute(); });
    connect(rule_, &QComboBox::currentIndexChanged, this, [this] { recompute(); });
    connect(choose, &QPushButton::clicked, this, [this] {
      if (!session_) return;
      const QString f = QFileDialog::getOpenFileName(
          this, tr("Calibration run"),
          QString::fromStdString(session_->path.parent_path().string()),
          tr("Run files (*.h5);;All files (*)"));
      if (!f.isEmpty()) set_calibration(f);
    });
    connect(show_accepted, &QPushButton::clicked, this, [this] { select(true); });
    connect(show_rejected, &QPushButton::clicked, this, [this] { select(false); });
    connect(table_, &QTableWidget::cellClicked, this, [this](int row, int) {
      if (state_ && row >= 0 && row < int(rows_.size()))
        emit state_->method_requested(rows_[size_t(row)]);
    });
  }

  QString name() const override { return "accept"; }
  QString title() const override { return tr("Accept"); }
  QWidget* widget() override { return this; }

  void attach(const ViewContext& c) override {
    state_ = c.state;
    selection_ = c.selection;
    connect(state_, &ViewState::detaching, this, [this] { set_session(nullptr); });
    connect(state_, &ViewState::session_changed, this, [this] { set_session(state_->session()); });
    connect(state_, &ViewState::method_changed, this, [this] { show_summary(); });
  }

  // The calibration run from `path`: read, derived as the session's, and
  // evaluated; an error names the file in a dialog and keeps the previous.
  bool set_calibration(const QString& path) {
    if (!session_) return false;
    try {
      set_calibration_quietly(path);
    } catch (const StunError& e) {
      show_message(
          this, MessageKind::Error, tr("Calibration run"),
          tr("%1 cannot calibrate this run:\n%2").arg(path, QString::fromStdString(e.what())));
      return false;
    }
    recompute();
    return true;
  }

  void set_alpha(double a) { alpha_->setValue(a); }
  void set_rule(AcceptRule r) { rule_->setCurrentIndex(rule_->findData(int(r))); }
  // The current method's decision (null before a session).
  const QueryDecisions* current() const {
    if (!state_ || state_->method() < 0) return nullptr;
    for (size_t i = 0; i < rows_.size(); ++i)
      if (rows_[i] == state_->method()) return &decisions_[i];
    return nullptr;
  }
  bool calibrated() const { return bool(calibration_); }

 private:
  void set_session(const Session* s) {
    session_ = s;
    calibration_.reset();
    calibration_run_.reset();
    calibration_path_.clear();
    if (s) {
      // The demo's layout: the validation split beside the test split.
      const auto beside = s->path.parent_path() / "val_run.h5";
      std::error_code ec;
      if (s->run.dataset.split != "val" && std::filesystem::is_regular_file(beside, ec) &&
          beside != s->path) {
        try {
          set_calibration_quietly(QString::fromStdString(beside.string()));
        } catch (const StunError&) {  // NOLINT(bugprone-empty-catch): not this run's; cross-fit
        }
      }
    }
    recompute();
  }

  // As set_calibration, throwing StunError instead of a dialog.
  void set_calibration_quietly(const QString& path) {
    auto run = std::make_unique<RunFile>(read_run_file(path.toStdString(), viewing_options()));
    DerivedOptions d = session_->derived;
    d.strict = false;
    (void)add_derived_methods(*run, d);
    EvaluateRunOptions ro;
    ro.radius_m = session_->evaluated.info.radius_m;
    for (const auto& m : session_->methods) ro.methods.push_back(m.name.toStdString());
    auto evaluated = std::make_unique<EvaluatedRun>(evaluate_run(*run, ro));
    (void)decide(*run, *evaluated, session_->run, session_->evaluated, DecideOptions());
    calibration_run_ = std::move(run);
    calibration_ = std::move(evaluated);
    calibration_path_ = path;
  }

  const MethodEvaluation* calibration_of(const std::string& name) const {
    if (!calibration_) return nullptr;
    for (const auto& [n, e] : calibration_->methods)
      if (n == name) return &e;
    return nullptr;
  }

  void recompute() {
    rows_.clear();
    decisions_.clear();
    table_->clear();
    table_->setRowCount(0);
    if (!session_) {
      calibration_label_->clear();
      summary_->clear();
      return;
    }
    calibration_label_->setText(
        calibration_
            ? tr("Calibrated on %1 (%2 split, %3 queries); applied to the open run (%4 split).")
                  .arg(shown_text(calibration_path_.toStdString()))
                  .arg(shown_text(calibration_->info.split))
                  .arg(calibration_->info.num_evaluated)
                  .arg(shown_text(session_->evaluated.info.split))
            : tr("No calibration run (choose one, e.g. the validation split): the open run's "
                 "queries are split in two halves at random, each decided by the rule "
                 "calibrated on the other."));
    DecideOptions opt;
    opt.alpha = alpha_->value();
    const auto rule = AcceptRule(rule_->currentData().toInt());
    const QStringList headers{tr("method"),        tr("scored by"),    tr("threshold"),
                              tr("accepted"),      tr("realized FDR"), tr("power"),
                              tr("accepted wrong")};
    table_->setColumnCount(int(headers.size()));
    table_->setHorizontalHeaderLabels(headers);
    for (size_t i = 0; i < session_->methods.size(); ++i) {
      const MethodData& m = session_->methods[i];
      QueryDecisions d;
      try {
        d = decide_queries(*m.eval, calibration_of(m.name.toStdString()), rule, opt);
      } catch (const StunError&) {
        continue;  // too few evaluated queries to split
      }
      const int row = table_->rowCount();
      table_->insertRow(row);
      QString thresholds;
      for (double t : d.thresholds)
        thresholds += (thresholds.isEmpty() ? "" : " / ") + number(t, "%.4g");
      const bool none = d.accepted.empty();
      const QStringList cells{m.label,
                              m.eval->decision_by_distance ? tr("top-1 distance") : tr("u"),
                              none ? tr("none passes") : thresholds,
                              number(d.accepted_fraction),
                              number(d.realized_fdr),
                              number(d.power),
                              QString::number(d.num_accepted_wrong)};
      for (int c = 0; c < cells.size(); ++c) {
        auto* item = new QTableWidgetItem(cells[c]);
        if (c >= 2) item->setTextAlignment(Qt::AlignRight | Qt::AlignVCenter);
        if (c == 4 && d.realized_fdr > opt.alpha && !none) item->setForeground(kWrongColour);
        table_->setItem(row, c, item);
      }
      rows_.push_back(int(i));
      decisions_.push_back(std::move(d));
    }
    show_summary();
  }

  void show_summary() {
    const QueryDecisions* d = current();
    if (!session_ || !d) {
      summary_->setText(session_ ? tr("Choose a method (a row, or the method list).") : QString());
      return;
    }
    const MethodData& m = session_->methods[size_t(state_->method())];
    for (size_t i = 0; i < rows_.size(); ++i)
      if (rows_[i] == state_->method()) table_->selectRow(int(i));
    summary_->setText(
        tr("<b>%1</b>: %2 of %3 top-1 matches accepted at alpha %4; %5 of them wrong, a realized "
           "FDR of <b>%6</b>; %7 of the %8 correct matches accepted (power %9).")
            .arg(m.label.toHtmlEscaped())
            .arg(d->accepted.size())
            .arg(d->queries.size())
            .arg(alpha_->value())
            .arg(d->num_accepted_wrong)
            .arg(number(d->realized_fdr))
            .arg(int64_t(d->accepted.size()) - d->num_accepted_wrong)
            .arg(d->num_correct)
            .arg(number(d->power)));
  }

  void select(bool accepted) {
    const QueryDecisions* d = current();
    if (!d || !selection_) return;
    std::vector<int64_t> out;
    if (accepted) {
      out = d->accepted;
    } else {
      std::set_difference(d->queries.begin(), d->queries.end(), d->accepted.begin(),
                          d->accepted.end(), std::back_inserter(out));
    }
    selection_->request_queries(out);
  }

  ViewState* state_ = nullptr;
  QuerySelection* selection_ = nullptr;
  const Session* session_ = nullptr;
  std::unique_ptr<RunFile> calibration_run_;
  std::unique_ptr<EvaluatedRun> calibration_;
  QString calibration_path_;
  std::vector<int> rows_;  // the table's rows: index into the session's methods
  std::vector<QueryDecisions> decisions_;
  QDoubleSpinBox* alpha_;
  QComboBox* rule_;
  QLabel* calibration_label_;
  QTableWidget* table_;
  QLabel* summary_;
};

}  // namespace

View* make_accept_view() { return new AcceptView; }

}  // namespace stun::ui

#include "accept_view.moc"
