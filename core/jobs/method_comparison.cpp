#include "core/jobs/method_comparison.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "core/eval/rank_correlation.h"
#include "core/eval/table.h"
#include "core/util/error.h"

namespace stun {

std::string agreement_label(Agreement a, const std::string& name_a, const std::string& name_b) {
  switch (a) {
    case Agreement::BothRight:
      return "both right";
    case Agreement::OnlyARight:
      return name_a + " right, " + name_b + " wrong";
    case Agreement::OnlyBRight:
      return name_a + " wrong, " + name_b + " right";
    case Agreement::BothWrong:
      return "both wrong";
  }
  return {};
}

MethodComparison compare_methods(const MethodEvaluation& a, const MethodEvaluation& b) {
  if (a.num_queries != b.num_queries || a.queries != b.queries)
    throw StunError("compare methods: the two methods were not evaluated on the same queries (" +
                    std::to_string(a.num_evaluated) + " of " + std::to_string(a.num_queries) +
                    " against " + std::to_string(b.num_evaluated) + " of " +
                    std::to_string(b.num_queries) + ")");
  const size_t nq = size_t(a.num_queries);
  if (a.correct.size() != nq || b.correct.size() != nq)
    throw StunError("compare methods: the correctness of a method does not cover every query");
  MethodComparison c;
  c.agreement.assign(nq, kNotEvaluated);
  c.queries = a.queries;
  c.both_uncertain = a.has_uncertainty && b.has_uncertainty;
  for (int64_t q : a.queries) {
    const bool ra = a.correct[size_t(q)] != 0, rb = b.correct[size_t(q)] != 0;
    const Agreement g = ra ? (rb ? Agreement::BothRight : Agreement::OnlyARight)
                           : (rb ? Agreement::OnlyBRight : Agreement::BothWrong);
    c.agreement[size_t(q)] = int8_t(g);
    ++c.counts[size_t(g)];
  }
  if (c.both_uncertain) {
    c.u_a.reserve(c.queries.size());
    c.u_b.reserve(c.queries.size());
    for (int64_t q : c.queries) {
      c.u_a.push_back(a.u[size_t(q)]);
      c.u_b.push_back(b.u[size_t(q)]);
    }
    c.rho = c.queries.size() >= 2 ? spearman(c.u_a, c.u_b) : 0.0;
  }
  return c;
}

std::string method_comparisons_csv(
    const std::vector<std::pair<std::string, const MethodEvaluation*>>& methods) {
  std::ostringstream out;
  out << "method_a,method_b,queries,both_right,a_right_b_wrong,a_wrong_b_right,both_wrong,"
         "spearman_rho\n";
  for (size_t i = 0; i < methods.size(); ++i) {
    for (size_t j = i + 1; j < methods.size(); ++j) {
      MethodComparison c;
      try {
        c = compare_methods(*methods[i].second, *methods[j].second);
      } catch (const StunError&) {
        continue;
      }
      out << csv_field(methods[i].first) << "," << csv_field(methods[j].first) << ","
          << c.queries.size();
      for (int64_t n : c.counts) out << "," << n;
      out << ",";
      if (c.both_uncertain && std::isfinite(c.rho)) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%.9g", c.rho);
        out << buf;
      }
      out << "\n";
    }
  }
  return out.str();
}

std::vector<char> agreement_mask(const MethodComparison& c, Agreement a) {
  std::vector<char> keep(c.agreement.size(), 0);
  for (size_t q = 0; q < keep.size(); ++q) keep[q] = c.agreement[q] == int8_t(a);
  return keep;
}

}  // namespace stun
