#include "core/eval/decision.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/util/error.h"

namespace stun {

DecisionCurve decision_curve(const std::vector<double>& u, const std::vector<char>& correct,
                             const std::vector<int64_t>& queries) {
  if (queries.empty()) throw StunError("decision metrics need at least one evaluated query");
  std::vector<int64_t> order = queries;
  for (int64_t q : order) {
    if (q < 0 || size_t(q) >= u.size() || size_t(q) >= correct.size())
      throw StunError("decision metrics: query " + std::to_string(q) + " out of range");
    if (!std::isfinite(u[size_t(q)]))
      throw StunError("decision metrics: query " + std::to_string(q) +
                      " has a non-finite uncertainty");
  }
  std::sort(order.begin(), order.end(), [&](int64_t a, int64_t b) {
    return u[size_t(a)] < u[size_t(b)] || (u[size_t(a)] == u[size_t(b)] && a < b);
  });
  DecisionCurve c;
  c.num_evaluated = int64_t(order.size());
  for (int64_t q : order) c.num_correct += correct[size_t(q)] ? 1 : 0;

  const int64_t num_wrong = c.num_evaluated - c.num_correct;
  int64_t tp = 0, wrong_before = 0;
  double concordant = 0;  // correct-wrong pairs with the correct more certain, ties half
  for (size_t i = 0; i < order.size();) {
    const double t = u[size_t(order[i])];
    int64_t group_correct = 0, group_wrong = 0;
    for (; i < order.size() && u[size_t(order[i])] == t; ++i)
      ++(correct[size_t(order[i])] ? group_correct : group_wrong);
    tp += group_correct;
    concordant += double(group_correct) * double(num_wrong - wrong_before - group_wrong) +
                  0.5 * double(group_correct) * double(group_wrong);
    wrong_before += group_wrong;
    c.threshold.push_back(t);
    c.precision.push_back(double(tp) / double(i));
    c.recall.push_back(c.num_correct > 0 ? double(tp) / double(c.num_correct) : 0.0);
  }
  c.auroc = c.num_correct > 0 && num_wrong > 0
                ? concordant / (double(c.num_correct) * double(num_wrong))
                : std::nan("");
  if (c.num_correct == 0) return c;  // every number 0 (see the header)
  // The ranking's leading run of correct queries has precision 1.
  int64_t lead = 0;
  while (lead < c.num_evaluated && correct[size_t(order[size_t(lead)])]) ++lead;
  c.recall_at_100p = double(lead) / double(c.num_correct);
  c.precision_at_r0 = lead > 0 ? 1.0 : 0.0;
  double prev_r = 0.0, prev_p = 1.0;
  for (size_t i = 0; i < c.recall.size(); ++i) {
    c.auc_pr += (c.recall[i] - prev_r) * 0.5 * (c.precision[i] + prev_p);
    prev_r = c.recall[i];
    prev_p = c.precision[i];
  }
  c.ep = 0.5 * (c.precision_at_r0 + c.recall_at_100p);
  return c;
}

}  // namespace stun
