#include "ui/gui/query_browser_view.h"

#include <QComboBox>
#include <QDockWidget>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QLineEdit>
#include <QPushButton>
#include <QTableView>
#include <QVBoxLayout>

#include <algorithm>
#include <sstream>

#include "core/jobs/method_comparison.h"
#include "core/jobs/query_condition.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/text.h"
#include "ui/charts/style.h"
#include "ui/gui/query_model.h"
#include "ui/gui/query_selection.h"
#include "ui/gui/session.h"
#include "ui/gui/view_state.h"

namespace stun::ui {

QueryBrowserView::QueryBrowserView()
    : table_(new QTableView),
      model_(new QueryTableModel(this)),
      proxy_(new QueryFilterProxy(this)),
      status_(new QLabel),
      condition_(new QLineEdit),
      agreement_box_(new QComboBox) {
  proxy_->setSourceModel(model_);
  table_->setModel(proxy_);
  selection_ = new QuerySelection(table_->selectionModel(), proxy_, this);
  table_->setSortingEnabled(true);
  table_->sortByColumn(QueryTableModel::Query, Qt::AscendingOrder);
  table_->setSelectionBehavior(QAbstractItemView::SelectRows);
  table_->setSelectionMode(QAbstractItemView::ExtendedSelection);
  table_->verticalHeader()->setVisible(false);
  table_->verticalHeader()->setDefaultSectionSize(22);
  table_->horizontalHeader()->setStretchLastSection(true);
  table_->setAlternatingRowColors(true);
  table_->setWordWrap(false);
  table_->setHorizontalScrollBarPolicy(Qt::ScrollBarAsNeeded);
  // Fixed widths from the header texts (sizing to contents would read all
  // rows); the uncertainty's six significant digits can be 11 characters.
  for (int c = 0; c < QueryTableModel::NumColumns; ++c) {
    const QString h = model_->headerData(c, Qt::Horizontal).toString();
    int w = std::max(c == 0 ? 52 : 68, table_->fontMetrics().horizontalAdvance(h) + 18);
    if (c == QueryTableModel::Uncertainty)
      w = std::max(w, table_->fontMetrics().horizontalAdvance("0.000161557") + 14);
    table_->setColumnWidth(c, w);
  }
  auto* clear = new QPushButton(tr("Show all"));
  clear->setToolTip(tr("Clear the filter (a reliability bin or a selection)"));
  connect(clear, &QPushButton::clicked, this, &QueryBrowserView::clear_filter);
  auto* only = new QPushButton(tr("Only selected"));
  only->setToolTip(tr("Filter the browser to the selected queries"));
  connect(only, &QPushButton::clicked, this, &QueryBrowserView::show_only_selected);
  auto* top = new QHBoxLayout;
  top->addWidget(status_, 1);
  top->addWidget(only);
  top->addWidget(clear);
  status_->setObjectName("browser_status");
  condition_->setObjectName("browser_condition");
  condition_->setClearButtonEnabled(true);
  connect(condition_, &QLineEdit::returnPressed, this,
          [this] { set_condition(condition_->text()); });
  connect(condition_, &QLineEdit::textChanged, this, [this](const QString& t) {
    if (t.isEmpty() && !condition_text_.isEmpty()) set_condition({});
  });
  agreement_box_->setObjectName("agreement_box");
  agreement_box_->setSizeAdjustPolicy(QComboBox::AdjustToMinimumContentsLengthWithIcon);
  agreement_box_->setMinimumContentsLength(16);
  agreement_box_->setToolTip(
      tr("With a second method (the toolbar's 'against' box): only the queries where the two "
         "methods' top-1 outcomes are as chosen"));
  connect(agreement_box_, &QComboBox::activated, this,
          [this](int index) { set_agreement_filter(agreement_box_->itemData(index).toInt()); });
  auto* filters = new QHBoxLayout;
  filters->addWidget(condition_, 1);
  filters->addWidget(agreement_box_);
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(4, 4, 4, 4);
  layout->addLayout(top);
  layout->addLayout(filters);
  layout->addWidget(table_);
  connect(proxy_, &QAbstractItemModel::layoutChanged, this, [this] {
    if (table_->currentIndex().isValid()) table_->scrollTo(table_->currentIndex());
  });
  // The other views' requests go to the rows.
  connect(selection_, &QuerySelection::current_requested, this, &QueryBrowserView::show_query);
  connect(selection_, &QuerySelection::queries_requested, this, &QueryBrowserView::select_queries);
  connect(selection_, &QuerySelection::step_requested, this, &QueryBrowserView::step);
}

void QueryBrowserView::attach(const ViewContext& context) {
  state_ = context.state;
  connect(state_, &ViewState::detaching, this, [this] {
    model_->set_method(nullptr, -1);
    proxy_->set_agreement({});
  });
  connect(state_, &ViewState::session_changed, this, &QueryBrowserView::session_changed);
  connect(state_, &ViewState::method_changed, this,
          [this](int method) { model_->set_method(state_->session(), method); });
  connect(state_, &ViewState::second_changed, this, &QueryBrowserView::second_changed);
  connect(state_, &ViewState::query_bins_changed, this,
          [this] { model_->set_bins(state_->query_bins()); });
  session_changed();
}

QImage QueryBrowserView::screenshot() {
  QWidget* dock = qobject_cast<QDockWidget*>(parentWidget());
  return (dock ? dock : static_cast<QWidget*>(this))->grab().toImage();
}

void QueryBrowserView::session_changed() {
  // A change of the same session's methods (derived methods, a slice) keeps
  // the condition and the agreement filter; another run lifts them.
  if (state_->session() != shown_ || !shown_) {
    shown_ = state_->session();
    agreement_ = -1;
    set_condition({});
  }
  size_attribute_columns();
  if (!state_->session()) status_->clear();
}

void QueryBrowserView::second_changed() {
  const Session* s = state_->session();
  const int method = state_->method(), second = state_->second();
  model_->set_second(second);
  size_attribute_columns();
  if (second < 0) agreement_ = -1;
  {
    const QSignalBlocker block(agreement_box_);
    agreement_box_->clear();
    agreement_box_->addItem(tr("all outcomes"), -1);
    if (s && method >= 0 && second >= 0) {
      const std::string a = s->methods[size_t(method)].name.toStdString();
      const std::string b = s->methods[size_t(second)].name.toStdString();
      for (int g = 0; g < kNumAgreements; ++g)
        agreement_box_->addItem(shown_text(agreement_label(Agreement(g), a, b)) +
                                    QString(" (%1)").arg(state_->comparison().counts[size_t(g)]),
                                g);
    }
    agreement_box_->setEnabled(second >= 0);
    agreement_box_->setCurrentIndex(std::max(0, agreement_box_->findData(agreement_)));
  }
  apply_agreement();
}

void QueryBrowserView::apply_agreement() {
  proxy_->set_agreement(agreement_ >= 0
                            ? agreement_mask(state_->comparison(), Agreement(agreement_))
                            : std::vector<char>{});
  update_status(proxy_->filter_active() ? tr("filtered") : QString());
}

bool QueryBrowserView::set_agreement_filter(int agreement) {
  if (!state_ || !state_->session() || agreement >= kNumAgreements) return false;
  if (agreement >= 0 && state_->second() < 0) return false;
  const int64_t current = selection_->current();
  agreement_ = std::max(-1, agreement);
  {
    const QSignalBlocker block(agreement_box_);
    agreement_box_->setCurrentIndex(std::max(0, agreement_box_->findData(agreement_)));
  }
  apply_agreement();
  // Stay on the current query when it passes, else go to the first that does.
  const QModelIndex i = proxy_->mapFromSource(model_->index(int(std::max<int64_t>(current, 0)), 0));
  if (i.isValid())
    show_query(current);
  else if (proxy_->rowCount() > 0)
    step(0);
  return true;
}

void QueryBrowserView::show_query(int64_t query) {
  const Session* s = state_ ? state_->session() : nullptr;
  if (!s || query < 0 || query >= s->run.dataset.num_queries()) return;
  QModelIndex i = proxy_->mapFromSource(model_->index(int(query), 0));
  if (!i.isValid()) {
    clear_filter();
    i = proxy_->mapFromSource(model_->index(int(query), 0));
  }
  if (!i.isValid() && proxy_->agreement_active()) {
    // Hidden by the method-against-method filter: lift it to show the query.
    agreement_ = -1;
    proxy_->set_agreement({});
    const QSignalBlocker block(agreement_box_);
    agreement_box_->setCurrentIndex(0);
    update_status();
    i = proxy_->mapFromSource(model_->index(int(query), 0));
  }
  table_->selectionModel()->setCurrentIndex(
      i, QItemSelectionModel::ClearAndSelect | QItemSelectionModel::Rows);
  table_->scrollTo(i);
}

void QueryBrowserView::select_queries(const std::vector<int64_t>& queries) {
  const Session* s = state_ ? state_->session() : nullptr;
  if (!s) return;
  proxy_->set_query_filter(queries, s->run.dataset.num_queries());
  const int rows = proxy_->rowCount();
  update_status(tr("filtered"));
  if (rows == 0) return;
  const QItemSelection all(proxy_->index(0, 0), proxy_->index(rows - 1, proxy_->columnCount() - 1));
  table_->selectionModel()->setCurrentIndex(proxy_->index(0, 0), QItemSelectionModel::NoUpdate);
  table_->selectionModel()->select(all, QItemSelectionModel::ClearAndSelect);
  table_->scrollToTop();
}

void QueryBrowserView::show_only_selected() {
  const Session* s = state_ ? state_->session() : nullptr;
  const std::vector<int64_t> selected = selection_->selected();
  const int64_t current = selection_->current();
  if (!s || selected.empty()) return;
  proxy_->set_query_filter(selected, s->run.dataset.num_queries());
  update_status(tr("selected"));
  const QModelIndex i = proxy_->mapFromSource(model_->index(int(current), 0));
  if (i.isValid()) table_->scrollTo(i);
}

void QueryBrowserView::clear_filter() {
  proxy_->clear_query_filter();
  update_status();
}

void QueryBrowserView::step(int delta) {
  const int rows = proxy_->rowCount();
  if (rows == 0) return;  // an empty filter: no row to move to
  const QModelIndex i = table_->currentIndex();
  const int row = std::clamp((i.isValid() ? i.row() : -1) + delta, 0, rows - 1);
  const QModelIndex next = proxy_->index(row, 0);
  table_->selectionModel()->setCurrentIndex(
      next, QItemSelectionModel::ClearAndSelect | QItemSelectionModel::Rows);
  table_->scrollTo(next);
}

bool QueryBrowserView::set_condition(const QString& text) {
  const Session* s = state_ ? state_->session() : nullptr;
  if (!s) {
    condition_text_.clear();
    proxy_->set_condition({});
    condition_->clear();
    condition_->setEnabled(false);
    condition_->setPlaceholderText(tr("open a run to filter its queries"));
    return text.trimmed().isEmpty();
  }
  const PlaceDataset& d = s->run.dataset;
  condition_->setEnabled(!d.q_attributes.empty());
  if (d.q_attributes.empty() || d.num_queries() == 0) {
    condition_->setPlaceholderText(tr("this run has no query attributes to filter on"));
  } else {
    // An example from the run's own first attribute.
    const Attribute& a = d.q_attributes.front();
    const QString example =
        a.is_text() ? shown_text(a.name + " = " + a.labels.front())
                    : shown_text(a.name) + " > " + QString::number(a.numbers.front(), 'g', 3);
    condition_->setPlaceholderText(
        tr("condition on the query attributes, e.g. %1 (Enter applies)").arg(example));
  }
  try {
    const QueryCondition c = parse_query_condition(text.toStdString(), d.q_attributes);
    condition_text_ = QString::fromStdString(to_string(c));
    proxy_->set_condition(c.empty() ? std::vector<char>{}
                                    : match_query_condition(c, d.q_attributes, d.num_queries()));
    condition_->setToolTip(
        c.empty() ? tr("Type a condition and press Enter: clauses joined by 'and', each "
                       "<attribute> <op> <value> with = != < <= > >=.")
                  : tr("In force: %1").arg(condition_text_));
    update_status(proxy_->filter_active() ? tr("filtered") : QString());
    return true;
  } catch (const StunError& e) {
    status_->setText(tr("<span style='color:#ca3e47'>%1</span>")
                         .arg(QString::fromUtf8(e.what()).toHtmlEscaped()));
    return false;
  }
}

void QueryBrowserView::update_status(const QString& filter) {
  const Session* s = state_ ? state_->session() : nullptr;
  if (!s) {
    status_->clear();
    return;
  }
  const int64_t total = s->run.dataset.num_queries();
  const int rows = proxy_->rowCount();
  QString text = rows == total && condition_text_.isEmpty() && !proxy_->filter_active() &&
                         !proxy_->agreement_active()
                     ? tr("all %1 queries").arg(total)
                     : tr("%1 of %2 queries").arg(rows).arg(total);
  if (!condition_text_.isEmpty()) text += tr(" where %1").arg(condition_text_.toHtmlEscaped());
  const int method = state_->method(), second = state_->second();
  if (agreement_ >= 0 && second >= 0 && method >= 0)
    text +=
        tr(", %1").arg(shown_text(agreement_label(Agreement(agreement_),
                                                  s->methods[size_t(method)].name.toStdString(),
                                                  s->methods[size_t(second)].name.toStdString()))
                           .toHtmlEscaped());
  if (!filter.isEmpty() && proxy_->filter_active()) text += " (" + filter + ")";
  status_->setText(text);
}

void QueryBrowserView::size_attribute_columns() {
  for (int c = QueryTableModel::NumColumns; c < model_->columnCount(); ++c) {
    const QString h = model_->headerData(c, Qt::Horizontal).toString();
    table_->setColumnWidth(c, std::max(68, table_->fontMetrics().horizontalAdvance(h) + 18));
  }
}

void QueryBrowserView::export_rows(const std::filesystem::path& path) const {
  const Session* s = state_ ? state_->session() : nullptr;
  if (!s) throw StunError("no run is open: no rows to export");
  auto cell = [](const QString& v) { return csv_field(v.toStdString()); };
  std::ostringstream out;
  const int cols = proxy_->columnCount();
  for (int c = 0; c < cols; ++c)
    out << (c ? "," : "") << cell(proxy_->headerData(c, Qt::Horizontal).toString());
  out << ",image\n";
  for (int r = 0; r < proxy_->rowCount(); ++r) {
    for (int c = 0; c < cols; ++c)
      out << (c ? "," : "") << cell(proxy_->index(r, c).data().toString());
    const int64_t q = proxy_->mapToSource(proxy_->index(r, 0)).row();
    out << "," << cell(QString::fromStdString(s->run.dataset.q_images[size_t(q)])) << "\n";
  }
  write_text_atomically(path, out.str());
}

}  // namespace stun::ui
