#include "ui/gui/overview_view.h"

#include <QApplication>
#include <QClipboard>
#include <QFileDialog>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QPushButton>
#include <QScrollBar>
#include <QTableWidget>
#include <QVBoxLayout>

#include <cmath>
#include <cstdio>

#include "core/eval/table.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "ui/charts/style.h"
#include "ui/gui/message.h"
#include "ui/gui/session.h"
#include "ui/gui/view_state.h"

namespace stun::ui {
namespace {

QTableWidget* compact_table(const QString& name) {
  auto* t = new QTableWidget;
  t->setObjectName(name);
  t->setEditTriggers(QAbstractItemView::NoEditTriggers);
  t->setSelectionMode(QAbstractItemView::ContiguousSelection);
  t->verticalHeader()->setVisible(false);
  t->horizontalHeader()->setSectionResizeMode(QHeaderView::ResizeToContents);
  t->setAlternatingRowColors(true);
  return t;
}

QTableWidgetItem* number_item(double v, const char* format = "%.3f") {
  char buf[32];
  std::snprintf(buf, sizeof buf, format, v);
  auto* item = new QTableWidgetItem(std::isfinite(v) ? QString(buf) : QString("-"));
  item->setTextAlignment(Qt::AlignRight | Qt::AlignVCenter);
  return item;
}

// As tall as its rows, with room for a horizontal scroll bar.
void fit_height(QTableWidget* t, int max_height) {
  t->resizeRowsToContents();
  int h = t->horizontalHeader()->sizeHint().height() + 2 * t->frameWidth() +
          t->horizontalScrollBar()->sizeHint().height() + 4;
  for (int r = 0; r < t->rowCount(); ++r) h += t->rowHeight(r);
  t->setFixedHeight(std::min(h, max_height));
}

std::vector<TableRow> rows_of(const Session& s) {
  std::vector<TableRow> rows;
  for (const auto& m : s.methods) rows.push_back({m.name.toStdString(), m.eval});
  return rows;
}

}  // namespace

OverviewView::OverviewView(QWidget* parent)
    : QWidget(parent),
      header_(new QLabel),
      table_(new QTableWidget),
      notes_(new QLabel),
      cities_label_(new QLabel),
      cities_(compact_table("overview_cities")),
      attributes_label_(new QLabel),
      attributes_(compact_table("overview_attributes")) {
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
  auto* save = new QPushButton(tr("Save as..."));
  connect(save, &QPushButton::clicked, this, [this] {
    const QString f = QFileDialog::getSaveFileName(
        this, tr("Save Table I"), "table1.md", tr("Markdown (*.md);;CSV (*.csv);;LaTeX (*.tex)"));
    if (f.isEmpty()) return;
    try {
      save_table(f.toStdString());
    } catch (const std::exception& e) {
      show_message(this, MessageKind::Error, tr("Cannot save Table I"),
                   QString::fromUtf8(e.what()));
    }
  });
  buttons->addSpacing(12);
  buttons->addWidget(save);
  buttons->addStretch(1);
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(16, 16, 16, 16);
  layout->setSpacing(12);
  layout->addWidget(header_);
  layout->addWidget(table_);
  layout->addLayout(buttons);
  layout->addWidget(notes_);
  cities_label_->setText(
      tr("<b>Each city alone</b> <span style='color:#666'>(the table above pools them; "
         "every query is ranked within its own city)</span>"));
  attributes_label_->setText(
      tr("<b>Uncertainty and the query attributes</b> <span style='color:#666'>(Spearman's "
         "rho; &gt; 0: more uncertain where the attribute is larger or the level holds)</span>"));
  for (QLabel* l : {cities_label_, attributes_label_}) l->setTextFormat(Qt::RichText);
  layout->addWidget(cities_label_);
  layout->addWidget(cities_);
  layout->addWidget(attributes_label_);
  layout->addWidget(attributes_);
  for (QWidget* w :
       std::initializer_list<QWidget*>{cities_label_, cities_, attributes_label_, attributes_})
    w->hide();
  layout->addStretch(1);
}

QString OverviewView::table_as(const QString& format) const {
  if (!session_) return {};
  const auto rows = rows_of(*session_);
  if (format == "csv") return QString::fromStdString(format_table_csv(rows));
  if (format == "latex") return QString::fromStdString(format_table_latex(rows));
  return QString::fromStdString(format_table_markdown(rows));
}

void OverviewView::save_table(const std::filesystem::path& path) const {
  const std::string ext = path.extension().string();
  const QString format = ext == ".csv" ? "csv" : ext == ".tex" ? "latex" : "markdown";
  if (ext != ".csv" && ext != ".tex" && ext != ".md")
    throw StunError(path.string() + ": unknown table format '" + ext + "' (use .csv, .md or .tex)");
  write_text_atomically(path, table_as(format).toStdString());
}

void OverviewView::attach(const ViewContext& c) {
  ViewState* state = c.state;
  connect(state, &ViewState::detaching, this, [this] { set_session(nullptr); });
  connect(state, &ViewState::session_changed, this,
          [this, state] { set_session(state->session()); });
}

View* make_overview_view() { return new OverviewView; }

void OverviewView::set_session(const Session* session) {
  session_ = session;
  table_->clear();
  table_->setRowCount(0);
  fill_breakdowns();
  if (!session_) {
    header_->clear();
    notes_->clear();
    return;
  }
  fill_header();
  QStringList notes;
  fill_table(notes);
  append_run_notes(notes);
  notes_->setText(notes.join("<br>"));
  // The table as tall as its rows (Table I has one row per method), with
  // room for the horizontal scroll bar a narrow window needs.
  fit_height(table_, 420);
}

void OverviewView::fill_header() {
  const RunFile& run = session_->run;
  const PlaceDataset& d = run.dataset;
  const auto& info = session_->evaluated.info;
  const int64_t evaluated =
      session_->methods.empty() ? 0 : session_->methods.front().eval->num_evaluated;
  header_->setText(
      tr("<h2 style='margin:0'>%1</h2>"
         "<p>dataset <b>%2</b>, split <b>%3</b> &nbsp;·&nbsp; %4 database images, %5 queries "
         "(%6 evaluated, %7 without a positive) &nbsp;·&nbsp; radius %8 m<br>"
         "<span style='color:#666'>%9 methods, written by %10 on %11</span></p>")
          .arg(QString::fromStdString(session_->path.filename().string()).toHtmlEscaped())
          .arg(shown_text(d.name).toHtmlEscaped())
          .arg(shown_text(d.split).toHtmlEscaped())
          .arg(d.num_db())
          .arg(d.num_queries())
          .arg(evaluated)
          .arg(d.num_queries() - evaluated)
          .arg(info.radius_m, 0, 'f', 1)
          .arg(session_->methods.size())
          .arg(shown_text(run.tool).toHtmlEscaped())
          .arg(shown_text(run.created).toHtmlEscaped()));
}

void OverviewView::fill_table(QStringList& notes) {
  // Columns: method, the seven metrics, then ECE of each.
  std::vector<MetricSpec> metrics;
  if (!session_->methods.empty())
    metrics = standard_metrics(session_->methods.front().eval->n_values);
  QStringList headers{tr("method")};
  for (const auto& m : metrics) headers << QString::fromStdString(m.short_name());
  for (const auto& m : metrics) headers << "ECE\n" + QString::fromStdString(m.short_name());
  headers << tr("AUC-PR") << tr("AUROC") << tr("R@100%P") << tr("EP");
  table_->setColumnCount(int(headers.size()));
  table_->setHorizontalHeaderLabels(headers);
  table_->setRowCount(int(session_->methods.size()));
  bool any_by_distance = false;
  for (size_t r = 0; r < session_->methods.size(); ++r)
    fill_method_row(r, metrics, notes, any_by_distance);
  if (any_by_distance) notes << QString::fromUtf8(kDecisionByDistanceNote).toHtmlEscaped();
}

void OverviewView::fill_method_row(size_t r, const std::vector<MetricSpec>& metrics,
                                   QStringList& notes, bool& any_by_distance) {
  const MethodData& m = session_->methods[r];
  const MethodEvaluation& e = *m.eval;
  auto* name = new QTableWidgetItem(m.label);
  name->setForeground(m.colour);
  QFont bold = name->font();
  bold.setBold(true);
  name->setFont(bold);
  if (m.record && m.record->is_derived())
    name->setToolTip(
        tr("derived from %1: %2").arg(shown_text(m.record->base), shown_text(m.record->notes)));
  else if (m.record)
    name->setToolTip(tr("kind %1, D = %2, Ds = %3")
                         .arg(shown_text(m.record->kind))
                         .arg(m.record->dim)
                         .arg(m.record->sigma_dim));
  table_->setItem(int(r), 0, name);
  int col = 1;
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
  for (double v : {e.decision.auc_pr, e.decision.auroc, e.decision.recall_at_100p, e.decision.ep}) {
    auto* item =
        new QTableWidgetItem((std::isfinite(v) ? QString::number(v, 'f', 3) : QString("-")) +
                             (e.decision_by_distance && std::isfinite(v) ? "*" : ""));
    if (e.decision_by_distance)
      item->setToolTip(tr("%1 has no uncertainty: ranked by its top-1 distance").arg(m.label));
    item->setTextAlignment(Qt::AlignRight | Qt::AlignVCenter);
    table_->setItem(int(r), col++, item);
    any_by_distance = any_by_distance || e.decision_by_distance;
  }
  if (m.record && !m.record->notes.empty() && !m.record->is_derived())
    notes << "<b>" + m.label.toHtmlEscaped() +
                 "</b>: " + shown_text(m.record->notes).toHtmlEscaped();
  if (m.record && !m.record->warning.empty()) {
    // The method's name cell says so too, for a reader of the table alone.
    name->setText(m.label + QString::fromUtf8(" \u26a0"));
    name->setToolTip(name->toolTip() + "\n" + shown_text(m.record->warning));
    notes << tr("<span style='color:#ca3e47'><b>%1</b>: warning: %2</span>")
                 .arg(m.label.toHtmlEscaped(), shown_text(m.record->warning).toHtmlEscaped());
  }
}

void OverviewView::append_run_notes(QStringList& notes) {
  QStringList derived;
  for (const MethodData& m : session_->methods)
    if (m.record && m.record->is_derived()) derived << m.label.toHtmlEscaped();
  if (!derived.isEmpty()) {
    notes << tr("<b>%1</b> are derived, training-free uncertainties of their base method's "
                "ranking: <i>l2</i> the top-1 distance, <i>pa</i> d1/d2, <i>sue</i> the "
                "spatial spread of the top-%2 database positions. The Methods menu turns them on "
                "and off.")
                 .arg(derived.join(", "))
                 .arg(session_->derived.sue.k);
  }
  for (const std::string& n : session_->derived_notes) notes << shown_text(n).toHtmlEscaped();
  if (session_->num_missing_images > 0) {
    notes << tr("<span style='color:#ca3e47'>%1 images are missing (placeholders are shown), "
                "e.g. %2</span>")
                 .arg(session_->num_missing_images)
                 .arg(shown_text(session_->missing_images.front()).toHtmlEscaped());
  }
}

QString OverviewView::notes_text() const { return notes_->text(); }

void OverviewView::fill_breakdowns() {
  for (QTableWidget* t : {cities_, attributes_}) {
    t->clear();
    t->setRowCount(0);
  }
  const bool pooled = session_ && !session_->cities.empty();
  const bool attrs = session_ && !session_->correlations.empty();
  cities_label_->setVisible(pooled);
  cities_->setVisible(pooled);
  attributes_label_->setVisible(attrs);
  attributes_->setVisible(attrs);
  if (pooled) {
    cities_->setColumnCount(8);
    cities_->setHorizontalHeaderLabels({tr("city"), tr("method"), tr("queries"), tr("r@1"),
                                        tr("r@5"), tr("AP"), tr("ECE r@1"), tr("AUC-PR")});
    int row = 0;
    for (const auto& [city, ev] : session_->cities) {
      for (const auto& [name, e] : ev.methods) {
        cities_->insertRow(row);
        cities_->setItem(row, 0, new QTableWidgetItem(shown_text(city)));
        auto* m = new QTableWidgetItem(shown_text(name));
        const int mi = session_->method_index(QString::fromStdString(name));
        if (mi >= 0) m->setForeground(session_->methods[size_t(mi)].colour);
        cities_->setItem(row, 1, m);
        cities_->setItem(row, 2, number_item(double(e.num_evaluated), "%.0f"));
        cities_->setItem(row, 3, number_item(e.recall.count(1) ? e.recall.at(1) : NAN));
        cities_->setItem(row, 4, number_item(e.recall.count(5) ? e.recall.at(5) : NAN));
        cities_->setItem(row, 5, number_item(e.pr.ap));
        const Calibration* c =
            e.has_uncertainty ? e.calibration.find({MetricSpec::Kind::Recall, 1}) : nullptr;
        cities_->setItem(row, 6, number_item(c ? c->ece : NAN));
        auto* auc = number_item(e.decision.auc_pr);
        if (e.decision_by_distance) auc->setText(auc->text() + "*");
        cities_->setItem(row, 7, auc);
        ++row;
      }
    }
    fit_height(cities_, 360);
  }
  if (attrs) {
    const AttributeCorrelations& c = session_->correlations;
    QStringList headers{tr("attribute"), tr("queries")};
    for (const auto& r : c.rows) headers << shown_text(r.method);
    attributes_->setColumnCount(int(headers.size()));
    attributes_->setHorizontalHeaderLabels(headers);
    attributes_->setRowCount(int(c.attributes.size()));
    for (size_t i = 0; i < c.attributes.size(); ++i) {
      attributes_->setItem(int(i), 0, new QTableWidgetItem(shown_text(c.attributes[i])));
      attributes_->setItem(int(i), 1, number_item(double(c.counts[i]), "%.0f"));
      for (size_t j = 0; j < c.rows.size(); ++j)
        attributes_->setItem(int(i), int(j) + 2, number_item(c.rows[j].rho[i], "%+.3f"));
    }
    fit_height(attributes_, 420);
  }
}

}  // namespace stun::ui
