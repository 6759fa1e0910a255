#include "core/eval/recognition.h"

#include <algorithm>
#include <cctype>
#include <numeric>
#include <unordered_set>

#include "core/util/error.h"

namespace stun {

std::string MetricSpec::name() const {
  switch (kind) {
    case Kind::Recall:
      return "recall@" + std::to_string(n);
    case Kind::Map:
      return "map@" + std::to_string(n);
    case Kind::Ap:
      return "ap";
  }
  return "?";
}

std::string MetricSpec::short_name() const {
  switch (kind) {
    case Kind::Recall:
      return "r@" + std::to_string(n);
    case Kind::Map:
      return "mAP@" + std::to_string(n);
    case Kind::Ap:
      return "AP";
  }
  return "?";
}

MetricSpec MetricSpec::parse(const std::string& text) {
  std::string t;
  for (char c : text) t += char(std::tolower(static_cast<unsigned char>(c)));
  if (t == "ap") return MetricSpec{Kind::Ap, 0};
  const auto at = t.find('@');
  if (at != std::string::npos) {
    const std::string head = t.substr(0, at), tail = t.substr(at + 1);
    int n = 0;
    bool digits = !tail.empty() && tail.size() < 6 &&
                  std::all_of(tail.begin(), tail.end(), [](char c) { return std::isdigit(c); });
    if (digits) n = std::stoi(tail);
    if (digits && n >= 1) {
      if (head == "r" || head == "recall") return MetricSpec{Kind::Recall, n};
      if (head == "map") return MetricSpec{Kind::Map, n};
    }
  }
  throw StunError("unknown metric '" + text + "' (use r@N, mAP@N or AP, e.g. r@1, mAP@5)");
}

std::vector<MetricSpec> standard_metrics(const std::vector<int>& n_values) {
  std::vector<MetricSpec> out;
  out.reserve(2 * n_values.size() + 1);
  for (int n : n_values) out.push_back({MetricSpec::Kind::Recall, n});
  for (int n : n_values) out.push_back({MetricSpec::Kind::Map, n});
  out.push_back({MetricSpec::Kind::Ap, 0});
  return out;
}

namespace {

void require_k(const Retrieval& r, int n, const char* metric) {
  if (n < 1) throw StunError(std::string(metric) + ": N must be at least 1");
  if (n > r.k()) {
    throw StunError(std::string(metric) + "@" + std::to_string(n) + " needs " + std::to_string(n) +
                    " predictions per query but the retrieval holds K = " + std::to_string(r.k()));
  }
}

}  // namespace

bool top1_correct(const Retrieval& r, const Positives& p, int64_t q) {
  return r.k() > 0 && p.contains(q, r.preds(q, 0));
}

double recall_at(const Retrieval& r, const Positives& p, const std::vector<int64_t>& queries,
                 int n) {
  require_k(r, n, "recall");
  if (queries.empty()) return 0.0;
  int64_t hits = 0;
  for (int64_t q : queries) {
    const int64_t* row = r.preds.row(q);
    for (int i = 0; i < n; ++i) {
      if (p.contains(q, row[i])) {
        ++hits;
        break;
      }
    }
  }
  return double(hits) / double(queries.size());
}

double average_precision_at(const Retrieval& r, const Positives& p, int64_t q, int n) {
  const int64_t* row = r.preds.row(q);
  const int64_t positives = p.count(q);
  if (positives == 0) return 0.0;
  double sum = 0.0;
  int hits = 0;
  for (int i = 0; i < n; ++i) {
    if (!p.contains(q, row[i])) continue;
    if (std::find(row, row + i, row[i]) != row + i) continue;  // repeated prediction
    ++hits;
    sum += double(hits) / double(i + 1);
  }
  return sum / double(std::min<int64_t>(positives, n));
}

double map_at(const Retrieval& r, const Positives& p, const std::vector<int64_t>& queries, int n) {
  require_k(r, n, "mAP");
  if (queries.empty()) return 0.0;
  double sum = 0.0;
  for (int64_t q : queries) sum += average_precision_at(r, p, q, n);
  return sum / double(queries.size());
}

PrCurve threshold_pr(const Retrieval& r, const Positives& p, const std::vector<int64_t>& queries,
                     int num_thresholds) {
  require_k(r, 1, "AP");
  PrCurve out;
  if (queries.empty() || num_thresholds < 2) return out;
  // Sort the queries' (d1, correct) by d1 once; each threshold is then a prefix.
  std::vector<std::pair<float, char>> d1;
  d1.reserve(queries.size());
  int64_t correct_total = 0;
  for (int64_t q : queries) {
    const char c = top1_correct(r, p, q) ? 1 : 0;
    correct_total += c;
    d1.emplace_back(r.dists(q, 0), c);
  }
  std::sort(d1.begin(), d1.end(), [](auto& a, auto& b) { return a.first < b.first; });
  const double lo = d1.front().first, hi = d1.back().first;
  size_t accepted = 0;
  int64_t tp = 0;
  for (int j = 0; j < num_thresholds; ++j) {
    // numpy.linspace: lo + j * step, the last value exactly hi.
    const double t =
        (j == num_thresholds - 1) ? hi : lo + double(j) * ((hi - lo) / double(num_thresholds - 1));
    while (accepted < d1.size() && double(d1[accepted].first) < t) {
      tp += d1[accepted].second;
      ++accepted;
    }
    const int64_t fp = int64_t(accepted) - tp;
    const int64_t fn = correct_total - tp;
    if (tp + fn == 0 || tp + fp == 0) continue;
    out.thresholds.push_back(t);
    out.recall.push_back(double(tp) / double(tp + fn));
    out.precision.push_back(double(tp) / double(tp + fp));
  }
  for (size_t j = 0; j + 1 < out.recall.size(); ++j) {
    out.ap += out.precision[j] * (out.recall[j + 1] - out.recall[j]);
  }
  return out;
}

double ranked_ap(const Retrieval& r, const Positives& p, const std::vector<int64_t>& queries) {
  require_k(r, 1, "ranked AP");
  std::vector<int64_t> order(queries);
  std::stable_sort(order.begin(), order.end(),
                   [&](int64_t a, int64_t b) { return r.dists(a, 0) < r.dists(b, 0); });
  double sum = 0.0;
  int64_t hits = 0;
  for (size_t i = 0; i < order.size(); ++i) {
    if (top1_correct(r, p, order[i])) {
      ++hits;
      sum += double(hits) / double(i + 1);
    }
  }
  return hits == 0 ? 0.0 : sum / double(hits);
}

double metric_value(const MetricSpec& m, const Retrieval& r, const Positives& p,
                    const std::vector<int64_t>& queries) {
  switch (m.kind) {
    case MetricSpec::Kind::Recall:
      return recall_at(r, p, queries, m.n);
    case MetricSpec::Kind::Map:
      return map_at(r, p, queries, m.n);
    case MetricSpec::Kind::Ap:
      return threshold_pr(r, p, queries).ap;
  }
  return 0.0;
}

}  // namespace stun
