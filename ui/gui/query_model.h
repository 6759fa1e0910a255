#pragma once
// The query browser's data: one row per query of the run for the current
// method (index, top-1 correct, uncertainty, distance and metres to the
// top-1, histogram spread, bin), and a proxy that sorts on the raw numbers
// and filters to a set of queries (a reliability bin, a selection).

#include <QAbstractTableModel>
#include <QSortFilterProxyModel>

#include <vector>

#include "ui/gui/session.h"

namespace stun::ui {

class QueryTableModel : public QAbstractTableModel {
  Q_OBJECT
 public:
  enum Column { Query, Correct, Uncertainty, Distance, Metres, Hs, Bin, NumColumns };

  explicit QueryTableModel(QObject* parent = nullptr);

  // Shows `method` of `session` (null clears); bin_of_query per query (-1
  // none) from the reliability view's current binning.
  void set_method(const Session* session, int method);
  void set_bins(std::vector<int64_t> bin_of_query);

  int rowCount(const QModelIndex& parent = {}) const override;
  int columnCount(const QModelIndex& parent = {}) const override;
  QVariant data(const QModelIndex& index, int role = Qt::DisplayRole) const override;
  QVariant headerData(int section, Qt::Orientation o, int role = Qt::DisplayRole) const override;

  // Value sorted on (NaN sorts last in ascending order).
  double sort_value(int row, int column) const;
  int64_t query_of_row(int row) const { return row; }

 private:
  const Session* session_ = nullptr;
  int method_ = -1;
  std::vector<int64_t> bin_;
  std::vector<double> metres_;
};

class QueryFilterProxy : public QSortFilterProxyModel {
  Q_OBJECT
 public:
  explicit QueryFilterProxy(QObject* parent = nullptr);

  // Only these queries pass (empty `queries` with `active` false: all).
  void set_query_filter(const std::vector<int64_t>& queries, int64_t num_queries);
  void clear_query_filter();
  bool filter_active() const { return active_; }

 protected:
  bool filterAcceptsRow(int row, const QModelIndex& parent) const override;
  bool lessThan(const QModelIndex& a, const QModelIndex& b) const override;

 private:
  std::vector<char> pass_;
  bool active_ = false;
};

}  // namespace stun::ui
