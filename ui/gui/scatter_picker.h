#pragma once
// Which query a click on a per-query scatter means: the point nearest to
// the click, with distances scaled by each axis's spread (an uncertainty
// near 1e-4 against a haze in [0, 1]). The Attributes tab and the
// method-against-method tab keep one each.

#include <QPointF>

#include <algorithm>
#include <cstdint>
#include <limits>
#include <vector>

namespace stun::ui {

struct ScatterPicker {
  std::vector<int64_t> queries;
  std::vector<double> x, y;  // one point per entry of queries

  void clear() {
    queries.clear();
    x.clear();
    y.clear();
  }
  // The query of the point nearest to `p`, -1 when there is none.
  int64_t pick(QPointF p) const {
    if (queries.empty()) return -1;
    auto spread = [](const std::vector<double>& v) {
      const auto [a, b] = std::minmax_element(v.begin(), v.end());
      return *b > *a ? *b - *a : 1.0;
    };
    const double sx = spread(x), sy = spread(y);
    size_t best = 0;
    double best_d = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < queries.size(); ++i) {
      const double dx = (x[i] - p.x()) / sx, dy = (y[i] - p.y()) / sy;
      const double d = dx * dx + dy * dy;
      if (d < best_d) best_d = d, best = i;
    }
    return queries[best];
  }
};

}  // namespace stun::ui
