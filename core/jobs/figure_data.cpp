#include "core/jobs/figure_data.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/eval/histogram_spread.h"
#include "core/util/error.h"

namespace stun {

std::vector<int64_t> extreme_queries(const MethodEvaluation& e, int count, bool most_uncertain) {
  if (!e.has_uncertainty || count <= 0) return {};
  std::vector<int64_t> q = e.queries;
  std::stable_sort(q.begin(), q.end(), [&](int64_t a, int64_t b) {
    const double ua = e.u[size_t(a)], ub = e.u[size_t(b)];
    if (ua != ub) return most_uncertain ? ua > ub : ua < ub;
    return a < b;
  });
  if (q.size() > size_t(count)) q.resize(size_t(count));
  return q;
}

QueryImageStats query_image_stats(const PlaceDataset& d, const std::vector<int64_t>& queries,
                                  const JobContext& ctx) {
  QueryImageStats s;
  s.hs.assign(d.q_images.size(), NAN);
  std::vector<char> missing(queries.size(), 0);
  const int64_t n = int64_t(queries.size());
  const int64_t chunk = 64;
  for (int64_t start = 0; start < n; start += chunk) {
    ctx.check_stop();
    ctx.report("histogram spread", double(start), double(n));
    const int64_t end = std::min(n, start + chunk);
#pragma omp parallel for schedule(dynamic)
    for (int64_t i = start; i < end; ++i) {
      const int64_t q = queries[size_t(i)];
      try {
        s.hs[size_t(q)] =
            histogram_spread(read_image(dataset_image_path(d.q_root, d.q_images[size_t(q)])));
      } catch (const StunError&) {
        missing[size_t(i)] = 1;
      }
    }
  }
  ctx.report("histogram spread", double(n), double(n));
  for (size_t i = 0; i < queries.size(); ++i) {
    if (missing[i])
      s.missing.push_back(dataset_image_path(d.q_root, d.q_images[size_t(queries[i])]).string());
  }
  return s;
}

std::vector<double> mean_per_bin(const Bins& b, const std::vector<double>& values) {
  std::vector<double> out;
  for (const auto& members : b.members) {
    double sum = 0.0;
    int64_t n = 0;
    for (int64_t q : members) {
      const double v = values[size_t(q)];
      if (std::isnan(v)) continue;
      sum += v;
      ++n;
    }
    out.push_back(n ? sum / double(n) : NAN);
  }
  return out;
}

LinearTrend weighted_trend(const std::vector<double>& x, const std::vector<double>& y,
                           const std::vector<double>& w) {
  STUN_CHECK_EQ(y.size(), x.size(), "trend inputs differ in length");
  STUN_CHECK_EQ(w.size(), x.size(), "trend inputs differ in length");
  double sw = 0, sx = 0, sy = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    if (std::isnan(y[i]) || !(w[i] > 0)) continue;
    sw += w[i];
    sx += w[i] * x[i];
    sy += w[i] * y[i];
  }
  LinearTrend t;
  if (sw <= 0) return t;
  const double mx = sx / sw, my = sy / sw;
  double sxx = 0, sxy = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    if (std::isnan(y[i]) || !(w[i] > 0)) continue;
    sxx += w[i] * (x[i] - mx) * (x[i] - mx);
    sxy += w[i] * (x[i] - mx) * (y[i] - my);
  }
  if (sxx <= 1e-12 * sw) return t;
  t.slope = sxy / sxx;
  t.intercept = my - t.slope * mx;
  t.valid = true;
  return t;
}

}  // namespace stun
