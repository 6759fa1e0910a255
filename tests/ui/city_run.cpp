#include "tests/ui/city_run.h"

#include <algorithm>
#include <cmath>

#include "core/eval/histogram_spread.h"
#include "core/eval/pixel_baseline.h"
#include "core/io/structure_file.h"
#include "core/jobs/evaluate_run.h"
#include "core/jobs/figure_data.h"
#include "tests/support/tiny_city.h"

namespace stun::testing {
namespace fs = std::filesystem;

RunFile make_city_run(const fs::path& city_dir, const std::vector<std::string>& methods,
                      bool with_training) {
  make_tiny_city(city_dir);
  // Image roots and the per-image tables' attributes, as `stun embed` reads it.
  PlaceDataset d = tiny_city_split(city_dir, "test");
  auto wanted = [&](const std::string& n) {
    return methods.empty() || std::find(methods.begin(), methods.end(), n) != methods.end();
  };
  const MatrixF db16 = pixel_descriptors(d.db_root, d.db_images, 16);
  const MatrixF q16 = pixel_descriptors(d.q_root, d.q_images, 16);
  std::vector<MethodDescriptors> ms;
  if (wanted("pixel16-hs")) {
    MethodDescriptors m;
    m.name = "pixel16-hs";
    m.db_mu = db16;
    m.q_mu = q16;
    m.q_sigma_sq = MatrixF(q16.rows, 1);
    m.db_sigma_sq = MatrixF(db16.rows, 1);
    for (int64_t q = 0; q < q16.rows; ++q) {
      const double hs =
          histogram_spread(read_image(dataset_image_path(d.q_root, d.q_images[size_t(q)])));
      m.q_sigma_sq(q, 0) = float(1.0 - hs);
    }
    for (int64_t i = 0; i < db16.rows; ++i) m.db_sigma_sq(i, 0) = 0.5f;
    ms.push_back(std::move(m));
  }
  if (wanted("pixel8-tex")) {
    MethodDescriptors m;
    m.name = "pixel8-tex";
    m.db_mu = pixel_descriptors(d.db_root, d.db_images, 8);
    m.q_mu = pixel_descriptors(d.q_root, d.q_images, 8);
    m.q_sigma_sq = MatrixF(m.q_mu.rows, 1);
    for (int64_t q = 0; q < m.q_mu.rows; ++q) {
      double mean = 0, sq = 0;
      for (int64_t c = 0; c < m.q_mu.cols; ++c) mean += m.q_mu(q, c);
      mean /= double(m.q_mu.cols);
      for (int64_t c = 0; c < m.q_mu.cols; ++c) sq += std::pow(m.q_mu(q, c) - mean, 2);
      m.q_sigma_sq(q, 0) = float(1.0 / (1.0 + 50.0 * sq / double(m.q_mu.cols)));
    }
    m.db_sigma_sq = MatrixF(m.db_mu.rows, 1, 0.5f);
    ms.push_back(std::move(m));
  }
  if (wanted("pixel16")) {
    MethodDescriptors m;
    m.name = "pixel16";
    m.db_mu = db16;
    m.q_mu = q16;
    ms.push_back(std::move(m));
  }
  RunFile run = build_run(d, std::move(ms), d.stun_radius(), 10);
  for (auto& m : run.methods) {
    m.notes = "raw-pixel baseline with a made-up variance (test fixture)";
    if (m.name == "pixel16") m.notes = "raw-pixel baseline (test fixture)";
  }
  if (with_training) {
    TrainingCurves t;
    t.name = "pixel16-hs";
    t.series = {{"epoch", {1, 2, 3, 4}},
                {"loss", {0.9, 0.6, 0.45, 0.4}},
                {"recall@1", {0.05, 0.08, 0.1, 0.11}},
                {"ece_recall@1", {0.5, 0.4, 0.35, 0.3}},
                {"tuples", {120, 118, 117, 117}},
                {"sigma_sq_mean", {0.4, 0.35, 0.33, 0.32}}};
    run.training.push_back(t);
  }
  run.tool = "stun-studio test fixture";
  return run;
}

}  // namespace stun::testing
