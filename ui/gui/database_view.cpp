#include "ui/gui/database_view.h"

#include <QAbstractTableModel>
#include <QBarSeries>
#include <QBarSet>
#include <QChart>
#include <QCoreApplication>
#include <QDialog>
#include <QDockWidget>
#include <QEvent>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QImage>
#include <QLabel>
#include <QListWidget>
#include <QMainWindow>
#include <QPixmap>
#include <QSortFilterProxyModel>
#include <QSplitter>
#include <QTableView>
#include <QVBoxLayout>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "core/jobs/figure_data.h"
#include "ui/charts/database_charts.h"
#include "ui/charts/style.h"
#include "ui/gui/figure_view.h"
#include "ui/gui/pair_view.h"
#include "ui/gui/query_selection.h"
#include "ui/gui/session.h"
#include "ui/gui/view_state.h"

namespace stun::ui {

// One row per database image: index, top-1 count, wrong top-1 count, metres
// to the nearest query, mean uncertainty of its top-1 queries, name.
class DatabaseTableModel : public QAbstractTableModel {
 public:
  enum Column { Index, Top1, Wrong, Nearest, MeanU, Name, NumColumns };
  using QAbstractTableModel::QAbstractTableModel;

  void set(const Session* s, const DatabaseStats* stats) {
    beginResetModel();
    session_ = s;
    stats_ = stats;
    ++version_;
    endResetModel();
  }
  // Changes whenever set() changes what the rows hold.
  uint64_t version() const { return version_; }
  int rowCount(const QModelIndex& parent = {}) const override {
    return parent.isValid() || !session_ ? 0 : int(session_->run.dataset.num_db());
  }
  int columnCount(const QModelIndex& parent = {}) const override {
    return parent.isValid() ? 0 : NumColumns;
  }
  double value(int row, int col) const {
    const size_t i = size_t(row);
    switch (col) {
      case Index:
        return double(row);
      case Top1:
        return double(stats_->top1[i]);
      case Wrong:
        return double(stats_->wrong_top1[i]);
      case Nearest:
        return stats_->nearest_query_m[i];
      case MeanU:
        return stats_->mean_u[i];
      default:
        return double(row);
    }
  }
  // What a column sorts by (the name column: the image's index). NaN sorts
  // last in descending order, as "no value".
  double sort_key(int row, int col) const {
    const double v = value(row, col);
    return std::isnan(v) ? -std::numeric_limits<double>::infinity() : v;
  }
  QVariant data(const QModelIndex& index, int role) const override {
    if (!index.isValid() || !session_) return {};
    const int row = index.row(), col = index.column();
    if (role == Qt::UserRole) return sort_key(row, col);
    if (role == Qt::TextAlignmentRole)
      return int((col == Name ? Qt::AlignLeft : Qt::AlignRight) | Qt::AlignVCenter);
    if (role == Qt::ForegroundRole && col == Wrong && stats_->wrong_top1[size_t(row)] > 0)
      return QBrush(kWrongColour);
    if (role != Qt::DisplayRole) return {};
    switch (col) {
      case Name:
        return shown_text(session_->run.dataset.db_images[size_t(row)]);
      case Nearest:
        return QString::number(value(row, col), 'f', 1);
      case MeanU: {
        const double v = value(row, col);
        return std::isnan(v) ? QString("-") : QString::number(v, 'g', 6);
      }
      default:
        return qlonglong(value(row, col));
    }
  }
  QVariant headerData(int section, Qt::Orientation o, int role) const override {
    if (o != Qt::Horizontal || role != Qt::DisplayRole) return {};
    static const char* names[] = {"image", "top-1 of", "wrongly", "m to query", "mean u", "name"};
    return section >= 0 && section < NumColumns ? QString(names[section]) : QVariant();
  }

 private:
  const Session* session_ = nullptr;
  const DatabaseStats* stats_ = nullptr;
  uint64_t version_ = 0;
};

namespace {

// Sorts on the model's numbers directly: through data() every comparison
// made two QVariants, and sorting 250,000 images took about 200 ms. The
// sort column's keys are gathered once per sort into one array (they are
// refreshed when the column or the model's rows change), so a comparison
// reads two doubles: 67 ms for 250,000 images when each comparison asked the
// model for its two keys.
class DatabaseSortProxy : public QSortFilterProxyModel {
 public:
  using QSortFilterProxyModel::QSortFilterProxyModel;

 protected:
  bool lessThan(const QModelIndex& a, const QModelIndex& b) const override {
    const auto* m = static_cast<const DatabaseTableModel*>(sourceModel());
    const int col = a.column();
    if (col != keys_column_ || m->version() != keys_version_ ||
        keys_.size() != size_t(m->rowCount())) {
      keys_.resize(size_t(m->rowCount()));
      for (int r = 0; r < m->rowCount(); ++r) keys_[size_t(r)] = m->sort_key(r, col);
      keys_column_ = col;
      keys_version_ = m->version();
    }
    return keys_[size_t(a.row())] < keys_[size_t(b.row())];
  }

 private:
  mutable std::vector<double> keys_;
  mutable int keys_column_ = -1;
  mutable uint64_t keys_version_ = 0;
};

}  // namespace

namespace {

QDockWidget* dock_of(QWidget* w) { return qobject_cast<QDockWidget*>(w->parentWidget()); }

}  // namespace

void DatabaseView::attach(const ViewContext& c) {
  ViewState* state = c.state;
  QuerySelection* selection = c.selection;
  connect(state, &ViewState::detaching, this, [this] { set_method(nullptr, -1, k_); });
  connect(state, &ViewState::method_changed, this,
          [this, state](int method) { set_method(state->session(), method, state->k()); });
  connect(state, &ViewState::k_changed, this, &DatabaseView::set_k);
  connect(this, &DatabaseView::query_activated, selection, &QuerySelection::request_current);
  connect(this, &DatabaseView::database_image_changed, state, &ViewState::set_database_image);
  connect(state, &ViewState::database_image_requested, this, [this](int64_t db) {
    if (QDockWidget* dock = dock_of(this)) {
      dock->show();
      dock->raise();
    }
    select_database_image(db);
  });
}

QImage DatabaseView::screenshot() {
  QDockWidget* dock = dock_of(this);
  auto* window = dock ? qobject_cast<QMainWindow*>(dock->parentWidget()) : nullptr;
  if (!window) return grab().toImage();
  const QList<QDockWidget*> others = window->tabifiedDockWidgets(dock);
  dock->raise();
  QCoreApplication::processEvents();
  QImage shot = grab().toImage();
  if (!others.isEmpty()) others.front()->raise();
  return shot;
}

View* make_database_view() { return new DatabaseView; }

DatabaseView::DatabaseView(QWidget* parent)
    : QWidget(parent),
      model_(new DatabaseTableModel(this)),
      proxy_(new DatabaseSortProxy(this)),
      table_(new QTableView),
      summary_(new QLabel),
      image_(new QLabel),
      caption_(new QLabel),
      retrievers_(new QListWidget),
      hubness_(new FigureView) {
  setObjectName("database_view");
  table_->setObjectName("database_table");
  retrievers_->setObjectName("database_retrievers");
  image_->setObjectName("database_image");
  hubness_->setObjectName("hubness_view");
  proxy_->setSourceModel(model_);
  proxy_->setSortRole(Qt::UserRole);
  table_->setModel(proxy_);
  table_->setSortingEnabled(true);
  table_->setSelectionBehavior(QAbstractItemView::SelectRows);
  table_->setSelectionMode(QAbstractItemView::SingleSelection);
  table_->verticalHeader()->setVisible(false);
  table_->verticalHeader()->setDefaultSectionSize(22);
  table_->horizontalHeader()->setStretchLastSection(true);
  table_->setAlternatingRowColors(true);
  image_->setMinimumWidth(200);
  image_->setFixedHeight(150);
  image_->setAlignment(Qt::AlignCenter);
  image_->setToolTip(tr("double-click: full resolution"));
  image_->installEventFilter(this);
  caption_->setWordWrap(true);
  connect(table_->selectionModel(), &QItemSelectionModel::currentRowChanged, this,
          [this](const QModelIndex& i) {
            if (!i.isValid()) return;
            current_ = proxy_->mapToSource(i).row();
            show_current();
          });
  connect(retrievers_, &QListWidget::itemActivated, this, [this](QListWidgetItem* item) {
    emit query_activated(item->data(Qt::UserRole).toLongLong());
  });
  connect(retrievers_, &QListWidget::itemClicked, this, [this](QListWidgetItem* item) {
    emit query_activated(item->data(Qt::UserRole).toLongLong());
  });
  auto* side = new QVBoxLayout;
  side->addWidget(image_);
  side->addWidget(caption_);
  side->addWidget(retrievers_, 1);
  auto* top = new QHBoxLayout;
  top->addWidget(table_, 3);
  top->addLayout(side, 2);
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(4, 4, 4, 4);
  layout->addWidget(summary_);
  layout->addLayout(top, 3);
  layout->addWidget(hubness_, 1);
}

DatabaseView::~DatabaseView() = default;

void DatabaseView::set_method(const Session* session, int method, int k) {
  session_ = session;
  method_ = method;
  k_ = k;
  current_ = -1;
  model_->set(nullptr, nullptr);
  hubness_->set_figure(nullptr);
  retrievers_->clear();
  image_->clear();
  caption_->clear();
  summary_->clear();
  if (!session_ || method_ < 0) return;
  const MethodData& m = session_->methods[size_t(method_)];
  stats_ = database_stats(session_->run.dataset, m.record->retrieval, *m.eval,
                          &session_->db_nearest_query_m());
  model_->set(session_, &stats_);
  // Widths from the headers (sizing to contents would read every row).
  for (int c = 0; c < DatabaseTableModel::Name; ++c) {
    const QString h = model_->headerData(c, Qt::Horizontal, Qt::DisplayRole).toString();
    table_->setColumnWidth(c, std::max(c == DatabaseTableModel::MeanU ? 80 : 52,
                                       table_->fontMetrics().horizontalAdvance(h) + 22));
  }
  int64_t hit = 0, distractors = 0;
  for (size_t i = 0; i < stats_.top1.size(); ++i) {
    hit += stats_.top1[i] > 0;
    distractors += stats_.wrong_top1[i] > 0;
  }
  summary_->setText(tr("%1: %2 database images, %3 are some query's top-1, %4 wrongly at least "
                       "once (distractors)")
                        .arg(m.label)
                        .arg(stats_.top1.size())
                        .arg(hit)
                        .arg(distractors));
  auto fig = make_hubness_figure(m.label, hubness_histogram(stats_.top1));
  if (QChart* c = fig->chart("hubness")) {
    for (QAbstractSeries* s : c->series()) {
      if (auto* bars = qobject_cast<QBarSeries*>(s)) {
        connect(bars, &QBarSeries::clicked, this,
                [this](int index, QBarSet*) { select_by_top1_count(index); });
      }
    }
  }
  hubness_->set_figure(std::move(fig));
  table_->sortByColumn(DatabaseTableModel::Top1, Qt::DescendingOrder);
  // The most retrieved image first: the likeliest hub.
  if (proxy_->rowCount() > 0) select_database_image(proxy_->mapToSource(proxy_->index(0, 0)).row());
}

void DatabaseView::set_k(int k) {
  k_ = k;
  show_current();
}

void DatabaseView::select_database_image(int64_t db) {
  if (!session_ || db < 0 || db >= session_->run.dataset.num_db()) {
    current_ = -1;
    show_current();
    return;
  }
  const QModelIndex i = proxy_->mapFromSource(model_->index(int(db), 0));
  table_->selectionModel()->setCurrentIndex(
      i, QItemSelectionModel::ClearAndSelect | QItemSelectionModel::Rows);
  table_->scrollTo(i);
  current_ = db;
  show_current();
}

bool DatabaseView::select_by_top1_count(int64_t count) {
  if (!session_) return false;
  int64_t best = -1;
  for (size_t i = 0; i < stats_.top1.size(); ++i) {
    if (stats_.top1[i] == count) {
      best = int64_t(i);
      break;
    }
  }
  if (best < 0) return false;
  table_->sortByColumn(DatabaseTableModel::Top1, Qt::DescendingOrder);
  select_database_image(best);
  return true;
}

bool DatabaseView::eventFilter(QObject* watched, QEvent* event) {
  if (watched == image_ && event->type() == QEvent::MouseButtonDblClick) {
    open_full_image();
    return true;
  }
  return QWidget::eventFilter(watched, event);
}

QDialog* DatabaseView::open_full_image() {
  if (!session_ || current_ < 0) return nullptr;
  const PlaceDataset& d = session_->run.dataset;
  return show_full_image(
      this, QString::fromStdString(
                dataset_image_path(d.db_root, d.db_images[size_t(current_)]).string()));
}

void DatabaseView::show_current() {
  retrievers_->clear();
  emit database_image_changed(session_ && method_ >= 0 ? current_ : -1);
  if (!session_ || method_ < 0 || current_ < 0) {
    image_->clear();
    caption_->clear();
    return;
  }
  const PlaceDataset& d = session_->run.dataset;
  const MethodData& m = session_->methods[size_t(method_)];
  const std::string& name = d.db_images[size_t(current_)];
  const QImage img(QString::fromStdString(dataset_image_path(d.db_root, name).string()));
  if (img.isNull()) {
    image_->setText(tr("(image not found)"));
  } else {
    image_->setPixmap(
        QPixmap::fromImage(img.scaled(360, 240, Qt::KeepAspectRatio, Qt::SmoothTransformation)));
  }
  const auto found = queries_retrieving(m.record->retrieval, *m.eval, current_, k_);
  caption_->setText(tr("database image %1: %2\ntop-1 of %3 queries (%4 wrongly); in the top-%5 "
                       "of %6")
                        .arg(current_)
                        .arg(shown_text(name))
                        .arg(stats_.top1[size_t(current_)])
                        .arg(stats_.wrong_top1[size_t(current_)])
                        .arg(k_)
                        .arg(found.size()));
  for (const Retriever& r : found) {
    const bool ok = session_->evaluated.positives.contains(r.query, current_);
    auto* item = new QListWidgetItem(
        tr("query %1, rank %2: %3").arg(r.query).arg(r.rank).arg(ok ? tr("right") : tr("wrong")));
    item->setData(Qt::UserRole, qlonglong(r.query));
    item->setForeground(ok ? kCorrectColour : kWrongColour);
    retrievers_->addItem(item);
  }
}

}  // namespace stun::ui
