#include "ui/gui/overview_view.h"

#include <QApplication>
#include <QClipboard>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QPushButton>
#include <QTableWidget>
#include <QVBoxLayout>

#include "core/eval/table.h"
#include "ui/gui/session.h"

namespace stun::ui {
namespace {

std::vector<TableRow> rows_of(const Session& s) {
  std::vector<TableRow> rows;
  for (const auto& m : s.methods) rows.push_back({m.name.toStdString(), m.eval});
  return rows;
}

}  // namespace

OverviewView::OverviewView(QWidget* parent)
    : QWidget(parent), header_(new QLabel), table_(new QTableWidget), notes_(new QLabel) {
  header_->setTextFormat(Qt::RichText);
  header_->setTextInteractionFlags(Qt::TextSelectableByMouse);
  header_->setWordWrap(true);
  notes_->setWordWrap(true);
  notes_->setTextFormat(Qt::RichText);
  table_->setEditTriggers(QAbstractItemView::NoEditTriggers);
  table_->setSelectionMode(QAbstractItemView::ContiguousSelection);
  table_->verticalHeader()->setVisible(false);
  table_->horizontalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
  table_->setAlternatingRowColors(true);
  auto* buttons = new QHBoxLayout;
  buttons->addWidget(new QLabel(tr("Copy Table I as:")));
  for (const auto& [label, format] :
       {std::pair<QString, QString>{"CSV", "csv"}, {"Markdown", "markdown"}, {"LaTeX", "latex"}}) {
    auto* b = new QPushButton(label);
    connect(b, &QPushButton::clicked, this,
            [this, format = format] { QApplication::clipboard()->setText(table_as(format)); });
    buttons->addWidget(b);
  }
  buttons->addStretch(1);
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(16, 16, 16, 16);
  layout->setSpacing(12);
  layout->addWidget(header_);
  layout->addWidget(table_);
  layout->addLayout(buttons);
  layout->addWidget(notes_);
  layout->addStretch(1);
}

QString OverviewView::table_as(const QString& format) const {
  if (!session_) return {};
  const auto rows = rows_of(*session_);
  if (format == "csv") return QString::fromStdString(format_table_csv(rows));
  if (format == "latex") return QString::fromStdString(format_table_latex(rows));
  return QString::fromStdString(format_table_markdown(rows));
}

void OverviewView::set_session(const Session* session) {
  session_ = session;
  table_->clear();
  table_->setRowCount(0);
  if (!session_) {
    header_->clear();
    notes_->clear();
    return;
  }
  const RunFile& run = session_->run;
  const PlaceDataset& d = run.dataset;
  const auto& info = session_->evaluated.info;
  const int64_t evaluated =
      session_->methods.empty() ? 0 : session_->methods.front().eval->num_evaluated;
  header_->setText(
      tr("<h2 style='margin:0'>%1</h2>"
         "<p>dataset <b>%2</b>, split <b>%3</b> &nbsp;·&nbsp; %4 database images, %5 queries "
         "(%6 evaluated, %7 without a positive) &nbsp;·&nbsp; radius %8 m &nbsp;·&nbsp; "
         "%9 methods<br><span style='color:#666'>written by %10 on %11</span></p>")
          .arg(QString::fromStdString(session_->path.filename().string()).toHtmlEscaped())
          .arg(QString::fromStdString(d.name).toHtmlEscaped())
          .arg(QString::fromStdString(d.split).toHtmlEscaped())
          .arg(d.num_db())
          .arg(d.num_queries())
          .arg(evaluated)
          .arg(d.num_queries() - evaluated)
          .arg(info.radius_m, 0, 'f', 1)
          .arg(session_->methods.size())
          .arg(QString::fromStdString(run.tool).toHtmlEscaped())
          .arg(QString::fromStdString(run.created).toHtmlEscaped()));

  // Columns: method, the seven metrics, then ECE of each.
  std::vector<MetricSpec> metrics;
  if (!session_->methods.empty())
    metrics = standard_metrics(session_->methods.front().eval->n_values);
  QStringList headers{tr("method"), tr("kind")};
  for (const auto& m : metrics) headers << QString::fromStdString(m.short_name());
  for (const auto& m : metrics) headers << "ECE " + QString::fromStdString(m.short_name());
  table_->setColumnCount(int(headers.size()));
  table_->setHorizontalHeaderLabels(headers);
  table_->setRowCount(int(session_->methods.size()));
  QStringList notes;
  for (size_t r = 0; r < session_->methods.size(); ++r) {
    const MethodData& m = session_->methods[r];
    const MethodEvaluation& e = *m.eval;
    auto* name = new QTableWidgetItem(m.name);
    name->setForeground(m.colour);
    QFont bold = name->font();
    bold.setBold(true);
    name->setFont(bold);
    table_->setItem(int(r), 0, name);
    table_->setItem(int(r), 1,
                    new QTableWidgetItem(QString::fromStdString(m.record ? m.record->kind : "")));
    int col = 2;
    for (const auto& spec : metrics) {
      double v = spec.kind == MetricSpec::Kind::Recall ? e.recall.at(spec.n)
                 : spec.kind == MetricSpec::Kind::Map  ? e.map.at(spec.n)
                                                       : e.pr.ap;
      auto* item = new QTableWidgetItem(QString::number(v, 'f', 3));
      item->setTextAlignment(Qt::AlignRight | Qt::AlignVCenter);
      table_->setItem(int(r), col++, item);
    }
    for (const auto& spec : metrics) {
      const Calibration* c = e.has_uncertainty ? e.calibration.find(spec) : nullptr;
      auto* item = new QTableWidgetItem(c ? QString::number(c->ece, 'f', 3) : QString("-"));
      item->setTextAlignment(Qt::AlignRight | Qt::AlignVCenter);
      table_->setItem(int(r), col++, item);
    }
    if (m.record && !m.record->notes.empty())
      notes << "<b>" + m.name.toHtmlEscaped() +
                   "</b>: " + QString::fromStdString(m.record->notes).toHtmlEscaped();
  }
  if (session_->num_missing_images > 0) {
    notes << tr("<span style='color:#ca3e47'>%1 images are missing (placeholders are shown), "
                "e.g. %2</span>")
                 .arg(session_->num_missing_images)
                 .arg(QString::fromStdString(session_->missing_images.front()).toHtmlEscaped());
  }
  notes_->setText(notes.join("<br>"));
  // The table as tall as its rows (Table I has one row per method).
  int h = table_->horizontalHeader()->height() + 2 * table_->frameWidth() + 2;
  for (int r = 0; r < table_->rowCount(); ++r) h += table_->rowHeight(r);
  table_->setFixedHeight(std::min(h, 400));
}

}  // namespace stun::ui
