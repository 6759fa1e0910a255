#include "core/eval/random_benchmark.h"

#include <cmath>
#include <random>

#include "core/util/error.h"

namespace stun {
namespace {

void normalise_row(float* row, int64_t dim) {
  double s = 0.0;
  for (int64_t j = 0; j < dim; ++j) s += double(row[j]) * row[j];
  const float inv = s > 0 ? float(1.0 / std::sqrt(s)) : 0.0f;
  for (int64_t j = 0; j < dim; ++j) row[j] *= inv;
}

}  // namespace

RandomBenchmark make_random_benchmark(const RandomBenchmarkSpec& spec) {
  if (!(spec.noise_min > 0) || !(spec.noise_max >= spec.noise_min)) {
    throw StunError("random benchmark: need 0 < noise_min <= noise_max");
  }
  if (spec.num_db < 1 || spec.num_queries < 1 || spec.dim < 1 || spec.num_clusters < 1) {
    throw StunError("random benchmark: sizes must be positive");
  }
  const int64_t sdim = spec.sigma_dim < 0 ? spec.dim : spec.sigma_dim;
  if (sdim < 1) throw StunError("random benchmark: the variance width must be positive");
  std::mt19937_64 rng(spec.seed);
  std::normal_distribution<float> gauss(0.0f, 1.0f);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  const double east0 = 584000.0, north0 = 4477000.0;  // Pittsburgh-like UTM offsets

  RandomBenchmark b;
  std::vector<std::pair<double, double>> centres;
  for (int64_t c = 0; c < spec.num_clusters; ++c) {
    const double east = east0 + 4000.0 * uni(rng);  // east first: the order draws happen in
    centres.emplace_back(east, north0 + 4000.0 * uni(rng));
  }
  b.utm_db = MatrixD(spec.num_db, 2);
  b.db_mu = MatrixF(spec.num_db, spec.dim);
  b.db_sigma_sq = MatrixF(spec.num_db, sdim);
  for (int64_t i = 0; i < spec.num_db; ++i) {
    const auto& c = centres[size_t(rng() % uint64_t(spec.num_clusters))];
    b.utm_db(i, 0) = c.first + spec.cluster_sigma_m * double(gauss(rng));
    b.utm_db(i, 1) = c.second + spec.cluster_sigma_m * double(gauss(rng));
    float* row = b.db_mu.row(i);
    for (int64_t j = 0; j < spec.dim; ++j) row[j] = gauss(rng);
    normalise_row(row, spec.dim);
    float* sig = b.db_sigma_sq.row(i);
    const float base = float(0.01 + 0.02 * uni(rng));
    for (int64_t j = 0; j < sdim; ++j) sig[j] = base * (0.8f + 0.4f * float(uni(rng)));
  }
  b.utm_q = MatrixD(spec.num_queries, 2);
  b.q_mu = MatrixF(spec.num_queries, spec.dim);
  b.q_sigma_sq = MatrixF(spec.num_queries, sdim);
  // Noise amplitude relative to the unit signal, log-uniform: small values
  // give easy queries, large ones push the true place out of the top ranks.
  const double scale = std::sqrt(double(spec.dim));
  for (int64_t q = 0; q < spec.num_queries; ++q) {
    const int64_t src = int64_t(rng() % uint64_t(spec.num_db));
    b.utm_q(q, 0) = b.utm_db(src, 0) + spec.query_offset_m * double(gauss(rng));
    b.utm_q(q, 1) = b.utm_db(src, 1) + spec.query_offset_m * double(gauss(rng));
    const double noise = std::exp(std::log(spec.noise_min) +
                                  (std::log(spec.noise_max) - std::log(spec.noise_min)) * uni(rng));
    const float* s = b.db_mu.row(src);
    float* row = b.q_mu.row(q);
    for (int64_t j = 0; j < spec.dim; ++j) row[j] = s[j] + float(noise / scale) * gauss(rng);
    normalise_row(row, spec.dim);
    float* sig = b.q_sigma_sq.row(q);
    const double level = 0.002 * noise * (0.7 + 0.6 * uni(rng));
    for (int64_t j = 0; j < sdim; ++j) sig[j] = float(level * (0.8 + 0.4 * uni(rng)));
  }
  return b;
}

}  // namespace stun
