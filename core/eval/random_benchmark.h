#pragma once
// Random descriptors with known structure, for benchmarks and GUI load tests:
// unit vectors, clustered UTM positions, queries that are noisy views of
// database places, and variances that grow with the noise (so uncertainty
// carries signal).

#include <cstdint>

#include "core/util/matrix.h"

namespace stun {

struct RandomBenchmarkSpec {
  int64_t num_db = 10000;
  int64_t num_queries = 7000;
  int64_t dim = 2048;
  int64_t num_clusters = 40;      // neighbourhoods of the random city
  double cluster_sigma_m = 60.0;  // spread of database positions per cluster
  double query_offset_m = 4.0;    // query position noise around its source place
  double noise_min = 2.0;         // query noise amplitude relative to the unit signal,
  double noise_max = 60.0;        // log-uniform between these
  uint64_t seed = 1;
  int64_t sigma_dim = -1;  // Ds of the variances: -1 for D, 1 for one value per image
};

struct RandomBenchmark {
  MatrixF db_mu, q_mu;              // unit rows
  MatrixF db_sigma_sq, q_sigma_sq;  // Ds = spec.sigma_dim columns (D when -1)
  MatrixD utm_db, utm_q;            // metres, offset to look like UTM
};

RandomBenchmark make_random_benchmark(const RandomBenchmarkSpec& spec);

}  // namespace stun
