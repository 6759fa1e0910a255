#include "ui/gui/view_state.h"

#include <utility>

#include "core/util/error.h"
#include "ui/gui/session.h"

namespace stun::ui {

ViewState::ViewState(QObject* parent) : QObject(parent) {}

const Session* ViewState::charts() const {
  if (!session_) return nullptr;
  return session_->slice ? session_->slice.get() : session_;
}

QString ViewState::slice_label() const {
  if (!session_ || !session_->slice) return {};
  return tr("%1: %2 of %3 queries")
      .arg(QString::fromStdString(session_->slice_condition))
      .arg(session_->slice_queries.size())
      .arg(session_->run.dataset.num_queries());
}

void ViewState::detach() {
  emit detaching();
  session_ = nullptr;
  method_ = -1;
  second_ = -1;
  comparison_ = {};
  query_bins_.clear();
}

void ViewState::attach(const Session* session) {
  session_ = session;
  method_ = -1;
  second_ = -1;
  comparison_ = {};
  emit session_changed();
}

namespace {

int method_of(const Session* s, int method) {
  return s && method >= 0 && method < int(s->methods.size()) ? method : -1;
}

}  // namespace

void ViewState::compare_with(int second) {
  second_ = method_ >= 0 ? method_of(session_, second) : -1;
  comparison_ = {};
  if (second_ < 0) return;
  try {
    comparison_ = compare_methods(*session_->methods[size_t(method_)].eval,
                                  *session_->methods[size_t(second_)].eval);
  } catch (const StunError&) {
    second_ = -1;  // not evaluated on the same queries: nothing to compare
  }
}

void ViewState::set_method(int method, int second) {
  method_ = method_of(session_, method);
  compare_with(second);
  emit method_changed(method_);
  emit second_changed(second_);
}

void ViewState::set_second(int second) {
  compare_with(second);
  emit second_changed(second_);
}

void ViewState::set_metric(const MetricSpec& metric) {
  metric_ = metric;
  emit metric_changed();
}

void ViewState::set_query_bins(std::vector<int64_t> bins, int num_bins, BinningKind kind) {
  query_bins_ = std::move(bins);
  num_bins_ = num_bins;
  binning_ = kind;
  emit query_bins_changed();
}

void ViewState::set_database_image(int64_t db) {
  database_image_ = db;
  emit database_image_changed(db);
}

void ViewState::set_k(int k) {
  if (k == k_) return;
  k_ = k;
  emit k_changed(k);
}

}  // namespace stun::ui
