#pragma once
// The query browser's data: one row per query of the run for the current
// method (index, top-1 correct, uncertainty, distance and metres to the
// top-1, histogram spread, bin; with a second method to compare against,
// its top-1 correctness, uncertainty and top-1 database image; then one
// column per query attribute of the dataset: MSLS's night and
// view_direction, the synthetic city's nuisances),
// and a proxy that sorts on the raw numbers and filters to a set of queries
// (a reliability bin, a selection) and to a condition on the attributes.

#include <QAbstractTableModel>
#include <QSortFilterProxyModel>

#include <vector>

#include "ui/gui/session.h"

namespace stun::ui {

class QueryTableModel : public QAbstractTableModel {
  Q_OBJECT
 public:
  enum Column { Query, Correct, Uncertainty, Distance, Metres, Hs, Bin, NumColumns };
  // The second method's columns, from NumColumns on while one is set.
  enum SecondColumn { SecondCorrect, SecondUncertainty, SecondTop1, NumSecondColumns };

  explicit QueryTableModel(QObject* parent = nullptr);

  // Shows `method` of `session` (null clears); bin_of_query per query (-1
  // none) from the reliability view's current binning.
  void set_method(const Session* session, int method);
  void set_bins(std::vector<int64_t> bin_of_query);
  // The method compared against (index into session->methods, -1 none):
  // adds or removes its columns. set_method() keeps it.
  void set_second(int method);
  int second() const { return second_; }
  // The first attribute column (after the second method's columns).
  int first_attribute_column() const;

  int rowCount(const QModelIndex& parent = {}) const override;
  int columnCount(const QModelIndex& parent = {}) const override;
  QVariant data(const QModelIndex& index, int role = Qt::DisplayRole) const override;
  QVariant headerData(int section, Qt::Orientation o, int role = Qt::DisplayRole) const override;

  // Value sorted on (NaN sorts last in ascending order).
  double sort_value(int row, int column) const;
  int64_t query_of_row(int row) const { return row; }
  // The query attribute shown in `column`, or null for the fixed columns.
  const Attribute* attribute_of_column(int column) const;

 private:
  const Session* session_ = nullptr;
  int method_ = -1;
  int second_ = -1;
  // Per text attribute column: each query's label's rank among the sorted
  // labels (what that column sorts on).
  std::vector<std::vector<double>> text_rank_;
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
  // Only queries with pass[q] != 0 (match_query_condition), on top of the
  // query filter; an empty vector lifts it.
  void set_condition(std::vector<char> pass);
  bool condition_active() const { return !condition_.empty(); }
  // Only queries with pass[q] != 0 of the method-against-method filter
  // (agreement_mask: A right and B wrong, ...), on top of both; an empty
  // vector lifts it.
  void set_agreement(std::vector<char> pass);
  bool agreement_active() const { return !agreement_.empty(); }

 protected:
  bool filterAcceptsRow(int row, const QModelIndex& parent) const override;
  bool lessThan(const QModelIndex& a, const QModelIndex& b) const override;

 private:
  std::vector<char> pass_;
  bool active_ = false;
  std::vector<char> condition_;
  std::vector<char> agreement_;
};

}  // namespace stun::ui
