#include "ui/gui/query_model.h"

#include <QBrush>
#include <QColor>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "ui/charts/style.h"

namespace stun::ui {

QueryTableModel::QueryTableModel(QObject* parent) : QAbstractTableModel(parent) {}

void QueryTableModel::set_method(const Session* session, int method) {
  beginResetModel();
  session_ = session;
  method_ = method;
  metres_.clear();
  if (session_ && method_ >= 0) {
    const PlaceDataset& d = session_->run.dataset;
    const Retrieval& r = session_->methods[size_t(method_)].record->retrieval;
    metres_.resize(size_t(d.num_queries()));
    for (int64_t q = 0; q < d.num_queries(); ++q)
      metres_[size_t(q)] = metres_between(d, q, r.preds(q, 0));
  }
  if (!session_) bin_.clear();
  if (!session_ || second_ >= int(session_->methods.size())) second_ = -1;
  text_rank_.clear();
  if (session_) {
    for (const Attribute& a : session_->run.dataset.q_attributes) {
      std::vector<double> rank;
      if (a.is_text()) {
        std::vector<std::string> levels = a.levels();
        std::sort(levels.begin(), levels.end());
        std::map<std::string, double> at;
        for (size_t i = 0; i < levels.size(); ++i) at[levels[i]] = double(i);
        rank.reserve(a.labels.size());
        for (const auto& l : a.labels) rank.push_back(at[l]);
      }
      text_rank_.push_back(std::move(rank));
    }
  }
  endResetModel();
}

void QueryTableModel::set_second(int method) {
  if (!session_ || method < 0 || method >= int(session_->methods.size())) method = -1;
  if (method == second_) return;
  beginResetModel();
  second_ = method;
  endResetModel();
}

int QueryTableModel::first_attribute_column() const {
  return NumColumns + (second_ >= 0 ? NumSecondColumns : 0);
}

void QueryTableModel::set_bins(std::vector<int64_t> bin_of_query) {
  bin_ = std::move(bin_of_query);
  if (rowCount() > 0) emit dataChanged(index(0, Bin), index(rowCount() - 1, Bin));
}

int QueryTableModel::rowCount(const QModelIndex& parent) const {
  if (parent.isValid() || !session_ || method_ < 0) return 0;
  return int(session_->run.dataset.num_queries());
}

int QueryTableModel::columnCount(const QModelIndex& parent) const {
  if (parent.isValid()) return 0;
  return first_attribute_column() + (session_ ? int(session_->run.dataset.q_attributes.size()) : 0);
}

const Attribute* QueryTableModel::attribute_of_column(int column) const {
  if (!session_ || column < first_attribute_column()) return nullptr;
  const auto& list = session_->run.dataset.q_attributes;
  const size_t i = size_t(column - first_attribute_column());
  return i < list.size() ? &list[i] : nullptr;
}

double QueryTableModel::sort_value(int row, int column) const {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const MethodData& m = session_->methods[size_t(method_)];
  const MethodEvaluation& e = *m.eval;
  const size_t q = size_t(row);
  switch (column) {
    case Query:
      return double(row);
    case Correct:
      return e.correct[q];
    case Uncertainty:
      return e.has_uncertainty ? e.u[q] : nan;
    case Distance:
      return m.record->retrieval.dists(row, 0);
    case Metres:
      return metres_[q];
    case Hs:
      return session_->hs[q];
    case Bin:
      return q < bin_.size() && bin_[q] >= 0 ? double(bin_[q] + 1) : nan;
  }
  if (second_ >= 0 && column < first_attribute_column()) {
    const MethodData& b = session_->methods[size_t(second_)];
    switch (column - NumColumns) {
      case SecondCorrect:
        return b.eval->correct[q];
      case SecondUncertainty:
        return b.eval->has_uncertainty ? b.eval->u[q] : nan;
      case SecondTop1:
        return double(b.record->retrieval.preds(row, 0));
    }
  }
  if (const Attribute* a = attribute_of_column(column)) {
    if (a->is_text()) return text_rank_[size_t(column - first_attribute_column())][q];
    return a->numbers[q];
  }
  return nan;
}

QVariant QueryTableModel::data(const QModelIndex& index, int role) const {
  if (!index.isValid() || !session_ || method_ < 0) return {};
  const int row = index.row(), col = index.column();
  const MethodEvaluation& e = *session_->methods[size_t(method_)].eval;
  const bool culled = session_->evaluated.positives.count(row) == 0;
  if (role == Qt::UserRole) return sort_value(row, col);
  if (role == Qt::TextAlignmentRole) return int(Qt::AlignRight | Qt::AlignVCenter);
  const bool second_col = second_ >= 0 && col >= NumColumns && col < first_attribute_column();
  const MethodEvaluation* be = second_ >= 0 ? session_->methods[size_t(second_)].eval : nullptr;
  if (role == Qt::ForegroundRole && (col == Correct || (second_col && col == NumColumns))) {
    if (culled) return QBrush(QColor(130, 130, 130));
    const auto& correct = col == Correct ? e.correct : be->correct;
    return QBrush(correct[size_t(row)] ? kCorrectColour : kWrongColour);
  }
  if (role == Qt::ToolTipRole && culled)
    return tr("No database image within the evaluation radius: not evaluated (culled).");
  if (role == Qt::ToolTipRole && second_col && col - NumColumns == SecondTop1) {
    const int64_t a = session_->methods[size_t(method_)].record->retrieval.preds(row, 0);
    const int64_t b = session_->methods[size_t(second_)].record->retrieval.preds(row, 0);
    return a == b ? tr("the same top-1 as %1").arg(session_->methods[size_t(method_)].label)
                  : tr("%1's top-1 is database image %2")
                        .arg(session_->methods[size_t(method_)].label)
                        .arg(a);
  }
  if (role != Qt::DisplayRole) return {};
  if (second_col) {
    const double v = sort_value(row, col);
    switch (col - NumColumns) {
      case SecondCorrect:
        return culled ? tr("culled") : be->correct[size_t(row)] ? tr("yes") : tr("no");
      case SecondUncertainty:
        return std::isnan(v) ? QString("-") : QString::number(v, 'g', 6);
      default:
        return QString::number(qlonglong(v));
    }
  }
  if (const Attribute* a = attribute_of_column(col)) {
    const std::string t = a->text(size_t(row));
    return t.empty() ? QString("-") : shown_text(t);
  }
  const double v = sort_value(row, col);
  switch (col) {
    case Query:
      return row;
    case Correct:
      return culled ? tr("culled") : e.correct[size_t(row)] ? tr("yes") : tr("no");
    case Bin:
      return std::isnan(v) ? QString("-") : QString::number(int(v));
    case Metres:
      return QString::number(v, 'f', 1);
    case Uncertainty:
      // Significant digits, not decimals: STUN's sigma^2 differ in the 4th
      // digit (1.00012), MC Dropout's are around 1e-4.
      return std::isnan(v) ? QString("-") : QString::number(v, 'g', 6);
    default:
      return std::isnan(v) ? QString("-") : QString::number(v, 'f', 4);
  }
}

QVariant QueryTableModel::headerData(int section, Qt::Orientation o, int role) const {
  if (o != Qt::Horizontal || role != Qt::DisplayRole) return {};
  switch (section) {
    case Query:
      return tr("query");
    case Correct:
      return tr("top-1 ok");
    case Uncertainty:
      return tr("uncertainty");
    case Distance:
      return tr("distance");
    case Metres:
      return tr("metres to top-1");
    case Hs:
      return tr("HS");
    case Bin:
      return tr("bin");
  }
  if (second_ >= 0 && section >= NumColumns && section < first_attribute_column()) {
    const QString b = session_->methods[size_t(second_)].label;
    switch (section - NumColumns) {
      case SecondCorrect:
        return tr("%1 ok").arg(b);
      case SecondUncertainty:
        return tr("%1 uncertainty").arg(b);
      default:
        return tr("%1 top-1").arg(b);
    }
  }
  if (const Attribute* a = attribute_of_column(section)) return shown_text(a->name);
  return {};
}

QueryFilterProxy::QueryFilterProxy(QObject* parent) : QSortFilterProxyModel(parent) {
  setSortRole(Qt::UserRole);
}

void QueryFilterProxy::set_query_filter(const std::vector<int64_t>& queries, int64_t num_queries) {
  pass_.assign(size_t(num_queries), 0);
  for (int64_t q : queries) {
    if (q >= 0 && q < num_queries) pass_[size_t(q)] = 1;
  }
  active_ = true;
  invalidateFilter();
}

void QueryFilterProxy::clear_query_filter() {
  active_ = false;
  pass_.clear();
  invalidateFilter();
}

void QueryFilterProxy::set_condition(std::vector<char> pass) {
  condition_ = std::move(pass);
  invalidateFilter();
}

void QueryFilterProxy::set_agreement(std::vector<char> pass) {
  agreement_ = std::move(pass);
  invalidateFilter();
}

bool QueryFilterProxy::filterAcceptsRow(int row, const QModelIndex&) const {
  auto passes = [row](const std::vector<char>& mask) {
    return mask.empty() || (size_t(row) < mask.size() && mask[size_t(row)]);
  };
  if (!passes(condition_) || !passes(agreement_)) return false;
  return !active_ || (size_t(row) < pass_.size() && pass_[size_t(row)]);
}

bool QueryFilterProxy::lessThan(const QModelIndex& a, const QModelIndex& b) const {
  auto* m = static_cast<const QueryTableModel*>(sourceModel());
  const double x = m->sort_value(a.row(), a.column()), y = m->sort_value(b.row(), b.column());
  if (std::isnan(x) || std::isnan(y)) {
    if (std::isnan(x) != std::isnan(y)) return std::isnan(y);
    return a.row() < b.row();
  }
  if (x != y) return x < y;
  return a.row() < b.row();
}

}  // namespace stun::ui
