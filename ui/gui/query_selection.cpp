#include "ui/gui/query_selection.h"

#include <QAbstractProxyModel>
#include <QItemSelectionModel>

#include <algorithm>

namespace stun::ui {

QuerySelection::QuerySelection(QItemSelectionModel* rows, const QAbstractProxyModel* proxy,
                               QObject* parent)
    : QObject(parent), rows_(rows), proxy_(proxy) {
  connect(rows_, &QItemSelectionModel::currentRowChanged, this,
          [this] { emit current_changed(current()); });
  connect(rows_, &QItemSelectionModel::selectionChanged, this, &QuerySelection::selection_changed);
}

int64_t QuerySelection::current() const {
  const QModelIndex i = rows_->currentIndex();
  if (!i.isValid()) return -1;
  return proxy_->mapToSource(i).row();
}

std::vector<int64_t> QuerySelection::selected() const {
  std::vector<int64_t> out;
  for (const QModelIndex& i : rows_->selectedRows()) out.push_back(proxy_->mapToSource(i).row());
  std::sort(out.begin(), out.end());
  return out;
}

void QuerySelection::set_slice(const std::vector<int64_t>& slice, int64_t num_queries) {
  sliced_ = !slice.empty();
  slice_ = slice;
  chart_index_.assign(sliced_ ? size_t(num_queries) : 0, -1);
  for (size_t i = 0; i < slice_.size(); ++i) {
    const int64_t q = slice_[i];
    if (q >= 0 && q < num_queries) chart_index_[size_t(q)] = int64_t(i);
  }
}

int64_t QuerySelection::to_whole(int64_t chart_query) const {
  if (!sliced_) return chart_query;
  return chart_query >= 0 && chart_query < int64_t(slice_.size()) ? slice_[size_t(chart_query)]
                                                                  : -1;
}

std::vector<int64_t> QuerySelection::to_charts(const std::vector<int64_t>& queries) const {
  std::vector<int64_t> out;
  for (int64_t q : queries) {
    if (q < 0) continue;
    if (!sliced_) {
      out.push_back(q);
    } else if (q < int64_t(chart_index_.size()) && chart_index_[size_t(q)] >= 0) {
      out.push_back(chart_index_[size_t(q)]);
    }
  }
  return out;
}

}  // namespace stun::ui
