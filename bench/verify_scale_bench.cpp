// stun verify at Pittsburgh30k size: 10,000 database images and 7,000
// queries at 640 x 480, top-10, SIFT and a fundamental matrix (the
// command's defaults), through the same job (verify_run_file) as the
// command. The images are the synthetic city's, rendered along its streets
// (the database every 1.5 m, the queries between them looking a little
// aside) and written once as JPEG into DIR; each query's ranking is its ten
// nearest database images by position. Prints, per phase, seconds and the
// peak memory, then the same job again on the warm cache, and the job on a
// quarter of the images for the memory's growth.
//
//   bench_verify_scale DIR [db] [queries]    (default 10000 7000)

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "core/io/run_file.h"
#include "core/jobs/verify_job.h"
#include "core/synth/city.h"
#include "core/synth/render.h"
#include "core/util/threads.h"

using namespace stun;
namespace fs = std::filesystem;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double peak_mb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_maxrss) / 1024.0;
}

struct Pose {
  double x, y, heading;
};

// Poses along every street, both sides, every `step` metres.
std::vector<Pose> poses(const synth::City& city, double step, double offset, double turn) {
  std::vector<Pose> out;
  for (const auto& st : city.streets()) {
    const double len = std::hypot(st.x1 - st.x0, st.y1 - st.y0);
    const double dir = std::atan2(st.y1 - st.y0, st.x1 - st.x0);
    for (double d = 5 + offset; d + 5 < len; d += step)
      for (double side : {0.6, -0.6})
        out.push_back({st.x0 + (st.x1 - st.x0) * d / len, st.y0 + (st.y1 - st.y0) * d / len,
                       dir + side + turn});
  }
  return out;
}

// `n` poses spread evenly over `all`.
std::vector<Pose> spread(const std::vector<Pose>& all, int64_t n) {
  std::vector<Pose> out;
  for (int64_t i = 0; i < n; ++i) out.push_back(all[size_t(i * int64_t(all.size()) / n)]);
  return out;
}

void render_all(const synth::City& city, const std::vector<Pose>& ps, const fs::path& dir) {
  fs::create_directories(dir);
  const auto t0 = std::chrono::steady_clock::now();
  int64_t made = 0;
#pragma omp parallel for schedule(dynamic, 8) reduction(+ : made)
  for (size_t i = 0; i < ps.size(); ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%06zu.jpg", i);
    if (fs::exists(dir / name)) continue;
    synth::Camera cam;
    cam.x = ps[i].x;
    cam.y = ps[i].y;
    cam.heading = ps[i].heading;
    cam.width = 640;
    cam.height = 480;
    cv::imwrite((dir / name).string(), synth::render_view(city, cam, synth::Conditions{}).image,
                {cv::IMWRITE_JPEG_QUALITY, 90});
    ++made;
  }
  if (made > 0)
    std::printf("rendered %lld images into %s in %.0f s\n", static_cast<long long>(made),
                dir.string().c_str(), seconds_since(t0));
}

// The run: positions, positives within 10 m, each query's ten nearest
// database images by position as its ranking.
RunFile make_run(const std::vector<Pose>& db, const std::vector<Pose>& q, const fs::path& dir,
                 int64_t ndb, int64_t nq) {
  RunFile run;
  PlaceDataset& d = run.dataset;
  d.name = "verify scale";
  d.split = "test";
  d.db_root = (dir / "db").string();
  d.q_root = (dir / "q").string();
  d.utm_db = MatrixD(ndb, 2);
  d.utm_q = MatrixD(nq, 2);
  for (int64_t i = 0; i < ndb; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%06lld.jpg", static_cast<long long>(i));
    d.db_images.emplace_back(name);
    d.utm_db(i, 0) = db[size_t(i)].x;
    d.utm_db(i, 1) = db[size_t(i)].y;
  }
  for (int64_t i = 0; i < nq; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "%06lld.jpg", static_cast<long long>(i));
    d.q_images.emplace_back(name);
    d.utm_q(i, 0) = q[size_t(i)].x;
    d.utm_q(i, 1) = q[size_t(i)].y;
  }
  d.pos_dist_thr = 25;
  d.pos_dist_sq_thr = 625;
  d.non_triv_pos_dist_sq_thr = 100;
  run.radius_m = 10;
  MethodRecord m;
  m.name = "nearest";
  m.kind = "external";
  m.dim = 2;
  m.db_mu = MatrixF(ndb, 2);
  m.q_mu = MatrixF(nq, 2);
  const int64_t k = 10;
  m.retrieval.preds = MatrixI64(nq, k);
  m.retrieval.dists = MatrixF(nq, k);
  run.positives.offsets = {0};
  std::vector<std::pair<double, int64_t>> order(static_cast<size_t>(ndb));
  for (int64_t qi = 0; qi < nq; ++qi) {
    for (int64_t i = 0; i < ndb; ++i) {
      const double dx = d.utm_db(i, 0) - d.utm_q(qi, 0), dy = d.utm_db(i, 1) - d.utm_q(qi, 1);
      order[size_t(i)] = {dx * dx + dy * dy, i};
    }
    std::partial_sort(order.begin(), order.begin() + k, order.end());
    for (int64_t j = 0; j < k; ++j) {
      m.retrieval.preds(qi, j) = order[size_t(j)].second;
      m.retrieval.dists(qi, j) = float(order[size_t(j)].first);
    }
    for (int64_t i = 0; i < ndb; ++i)
      if (order[size_t(i)].first <= 100 && i < k)
        run.positives.indices.push_back(order[size_t(i)].second);
    std::sort(run.positives.indices.begin() + run.positives.offsets.back(),
              run.positives.indices.end());
    run.positives.offsets.push_back(int64_t(run.positives.indices.size()));
  }
  run.methods.push_back(std::move(m));
  return run;
}

void report(const char* what, const VerifyResult& r, double wall) {
  std::printf(
      "%s: %lld images (%lld from the cache) in %.1f s, %lld pairs (%lld from the cache) in "
      "%.1f s; %.1f s in all; peak memory so far %.0f MB\n",
      what, static_cast<long long>(r.images), static_cast<long long>(r.images_cached),
      r.feature_seconds, static_cast<long long>(r.pairs), static_cast<long long>(r.pairs_cached),
      r.pair_seconds, wall, peak_mb());
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_verify_scale DIR [db] [queries]\n");
    return 2;
  }
  const fs::path dir = argv[1];
  const int64_t ndb = argc > 2 ? std::atoll(argv[2]) : 10000;
  const int64_t nq = argc > 3 ? std::atoll(argv[3]) : 7000;
  const int threads = set_thread_count(0);
  std::printf("%d threads; %lld database images, %lld queries, 640 x 480, top-10\n", threads,
              static_cast<long long>(ndb), static_cast<long long>(nq));
  const auto city = synth::City::generate(synth::CityParams{});
  const std::vector<Pose> db = spread(poses(*city, 1.5, 0.0, 0.0), ndb);
  const std::vector<Pose> q = spread(poses(*city, 1.5, 0.75, 0.12), nq);
  render_all(*city, db, dir / "db");
  render_all(*city, q, dir / "q");

  // A quarter first (memory's growth), then the whole set, then again.
  for (const int64_t part : {int64_t(4), int64_t(1)}) {
    const fs::path run_path = dir / ("run_1of" + std::to_string(part) + ".h5");
    const fs::path cache = dir / ("features_1of" + std::to_string(part) + ".h5");
    fs::remove(cache);
    write_run_file(run_path, make_run(db, q, dir, ndb / part, nq / part));
    VerifyOptions o;
    o.method = "nearest";
    o.cache = cache;
    auto t0 = std::chrono::steady_clock::now();
    const VerifyResult cold = verify_run_file(run_path, o);
    report(part == 1 ? "all, cold cache" : "a quarter, cold cache", cold, seconds_since(t0));
    if (part == 1) {
      t0 = std::chrono::steady_clock::now();
      const VerifyResult warm = verify_run_file(run_path, o);
      report("all, warm cache", warm, seconds_since(t0));
      std::printf("feature cache: %.0f MB\n", double(fs::file_size(cache)) / 1048576.0);
    }
  }
  return 0;
}
