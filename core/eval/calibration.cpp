#include "core/eval/calibration.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/util/error.h"

namespace stun {

std::vector<double> value_confidence(const Bins& bins, const std::vector<double>& u,
                                     const std::vector<int64_t>& queries) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (int64_t q : queries) {
    lo = std::min(lo, u[size_t(q)]);
    hi = std::max(hi, u[size_t(q)]);
  }
  const double span = hi - lo;
  std::vector<double> out;
  for (const auto& members : bins.members) {
    if (members.empty()) {
      out.push_back(std::numeric_limits<double>::quiet_NaN());
      continue;
    }
    double s = 0.0;
    for (int64_t q : members) s += span > 0 ? 1.0 - (u[size_t(q)] - lo) / span : 1.0;
    out.push_back(s / double(members.size()));
  }
  return out;
}

Calibration calibrate(const MetricSpec& m, const Bins& bins, const Retrieval& r, const Positives& p,
                      int64_t num_evaluated, ConfidenceKind conf, const std::vector<double>* u,
                      const std::vector<int64_t>* queries) {
  STUN_CHECK_GT(num_evaluated, 0, "calibration over no queries");
  Calibration c;
  c.metric = m;
  if (conf == ConfidenceKind::Value) {
    STUN_CHECK(u != nullptr && queries != nullptr,
               "value-based confidence needs the uncertainties and the evaluated queries");
    c.target = value_confidence(bins, *u, *queries);
  } else {
    c.target = bins.confidence;
  }
  for (size_t i = 0; i < bins.members.size(); ++i) {
    const auto& members = bins.members[i];
    if (members.empty()) {
      c.per_bin.push_back(std::numeric_limits<double>::quiet_NaN());
      continue;
    }
    const double v = metric_value(m, r, p, members);
    c.per_bin.push_back(v);
    const double gap = std::fabs(v - c.target[i]);
    c.ece += double(members.size()) / double(num_evaluated) * gap;
    c.mce = std::max(c.mce, gap);
  }
  return c;
}

}  // namespace stun
