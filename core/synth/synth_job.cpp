#include "core/synth/synth_job.h"

#include <algorithm>
#include <atomic>
#include <charconv>
#include <chrono>
#include <fstream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "core/eval/knn.h"
#include "core/eval/pixel_baseline.h"
#include "core/eval/positives.h"
#include "core/eval/recognition.h"
#include "core/io/structure_file.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/json_text.h"
#include "core/util/threads.h"

namespace stun::synth {
namespace fs = std::filesystem;
namespace {

constexpr double kUtmEast = 584000.0, kUtmNorth = 4477000.0;  // Pittsburgh-like offset
constexpr double kPi = 3.14159265358979323846;

// Locale-independent number formatting for the CSVs (shortest round trip).
std::string num(double v) {
  char buf[32];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

void write_bytes(const fs::path& path, const std::vector<uint8_t>& bytes) {
  write_atomically(path, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    out.flush();
    if (!out) throw StunError(path.string() + ": cannot write (disk full?)");
  });
}

// Runs work(i) for i in [0, n) on `threads` workers. The calling thread
// reports progress and polls the stop check; the first error is rethrown.
void parallel_for_each(int64_t n, int threads, const std::string& stage, const JobContext& ctx,
                       const std::function<void(int64_t)>& work) {
  std::atomic<int64_t> next{0}, done{0};
  std::atomic<bool> stop{false};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto worker = [&] {
    for (;;) {
      if (stop.load()) return;
      const int64_t i = next.fetch_add(1);
      if (i >= n) return;
      try {
        work(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        stop = true;
        return;
      }
      done.fetch_add(1);
    }
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < std::max(1, threads); ++t) pool.emplace_back(worker);
  bool cancelled = false;
  while (done.load() < n && !stop.load()) {
    ctx.report(stage, double(done.load()), double(n));
    if (ctx.stop && ctx.stop()) {
      cancelled = true;
      stop = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  for (auto& th : pool) th.join();
  if (error) std::rethrow_exception(error);
  if (cancelled) throw Cancelled();
  ctx.report(stage, double(n), double(n));
}

double degrees(double rad) { return rad * 180.0 / kPi; }

std::string query_csv(const SplitPlan& plan) {
  std::string s =
      "index,image,utm_east,utm_north,heading_deg,pitch_deg,limited_view,occluded_fraction,"
      "view_openness,brightness,contrast,blur_sigma_px,haze,histogram_spread,light,exposure,"
      "sun_elevation_deg,colour_temperature,season,noise_sigma,jpeg_quality,transients\n";
  for (size_t i = 0; i < plan.queries.size(); ++i) {
    const QueryCapture& q = plan.queries[i];
    const Conditions& c = q.conditions;
    s += std::to_string(i) + "," + q.image + "," + num(kUtmEast + q.camera.x) + "," +
         num(kUtmNorth + q.camera.y) + "," + num(degrees(q.camera.heading)) + "," +
         num(degrees(q.camera.pitch)) + "," + to_string(q.limited) + "," +
         num(q.occluded_fraction) + "," + num(q.view_openness) + "," + num(c.light * q.exposure) +
         "," + num(q.contrast) + "," + num(q.blur_sigma) + "," + num(c.haze) + "," +
         num(q.histogram_spread) + "," + num(c.light) + "," + num(q.exposure) + "," +
         num(degrees(c.sun_elevation)) + "," + num(c.colour_temperature) + "," + num(c.season) +
         "," + num(q.noise_sigma) + "," + std::to_string(q.jpeg_quality) + "," +
         std::to_string(q.transients.size()) + "\n";
  }
  return s;
}

std::string database_csv(const SplitPlan& plan) {
  std::string s = "index,image,place,utm_east,utm_north,heading_deg,pitch_deg\n";
  for (size_t i = 0; i < plan.db.size(); ++i) {
    const DbCapture& d = plan.db[i];
    s += std::to_string(i) + "," + d.image + "," + std::to_string(d.place) + "," +
         num(kUtmEast + d.camera.x) + "," + num(kUtmNorth + d.camera.y) + "," +
         num(degrees(d.camera.heading)) + "," + num(degrees(d.camera.pitch)) + "\n";
  }
  return s;
}

PlaceDataset split_dataset(const SplitPlan& plan, const fs::path& out) {
  PlaceDataset d;
  d.name = kDatasetName;
  d.split = plan.region.name;
  d.db_root = (out / "database").string();
  d.q_root = (out / "queries").string();
  d.utm_db = MatrixD(int64_t(plan.db.size()), 2);
  d.utm_q = MatrixD(int64_t(plan.queries.size()), 2);
  for (size_t i = 0; i < plan.db.size(); ++i) {
    d.db_images.push_back(plan.db[i].image);
    d.utm_db(int64_t(i), 0) = kUtmEast + plan.db[i].camera.x;
    d.utm_db(int64_t(i), 1) = kUtmNorth + plan.db[i].camera.y;
  }
  for (size_t i = 0; i < plan.queries.size(); ++i) {
    d.q_images.push_back(plan.queries[i].image);
    d.utm_q(int64_t(i), 0) = kUtmEast + plan.queries[i].camera.x;
    d.utm_q(int64_t(i), 1) = kUtmNorth + plan.queries[i].camera.y;
  }
  d.pos_dist_thr = 25.0;
  d.pos_dist_sq_thr = 625.0;
  d.non_triv_pos_dist_sq_thr = 100.0;
  return d;
}

void check_writable(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw StunError(dir.string() + ": cannot create folder: " + ec.message());
  const fs::path probe = dir / ".stun-write-test";
  {
    std::ofstream f(probe);
    if (!f) throw StunError(dir.string() + ": folder is not writable");
  }
  fs::remove(probe, ec);
}

// The database view of the query's place with the closest heading, or -1.
int64_t matching_db_view(const SplitPlan& plan, const QueryCapture& q) {
  int64_t best = -1;
  double best_score = 1e300;
  for (size_t i = 0; i < plan.db.size(); ++i) {
    const Camera& c = plan.db[i].camera;
    const double d = std::hypot(c.x - q.camera.x, c.y - q.camera.y);
    if (d > 10.0 || plan.db[i].camera.pitch > 0.2) continue;
    double dh = std::fabs(std::remainder(c.heading - q.camera.heading, 2 * kPi));
    const double score = dh * 20.0 + d;  // radians matter more than metres
    if (score < best_score) best_score = score, best = int64_t(i);
  }
  return best;
}

cv::Mat labelled(const fs::path& file, const std::string& label, int scale) {
  cv::Mat img = cv::imread(file.string(), cv::IMREAD_COLOR);
  if (img.empty()) throw StunError(file.string() + ": cannot read back the rendered image");
  cv::resize(img, img, cv::Size(img.cols * scale, img.rows * scale), 0, 0, cv::INTER_LINEAR);
  const double fs = 0.35 * scale * std::max(1.0, img.cols / 256.0);
  cv::putText(img, label, cv::Point(4, img.rows - 6), cv::FONT_HERSHEY_SIMPLEX, fs,
              cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
  cv::putText(img, label, cv::Point(4, img.rows - 6), cv::FONT_HERSHEY_SIMPLEX, fs,
              cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  return img;
}

// A contact sheet of the split: rows of (database view, query) pairs of the
// same place, then a row of limited-view queries. For a quick look at the data.
void write_sample_sheet(const SplitPlan& plan, const fs::path& out, const fs::path& file) {
  const int scale = plan.db.front().camera.width < 200 ? 2 : 1;
  std::vector<cv::Mat> rows;
  std::vector<cv::Mat> row;
  int pairs = 0;
  const size_t step = std::max<size_t>(1, plan.queries.size() / 40);
  for (size_t i = 0; i < plan.queries.size() && pairs < 8; i += step) {
    const QueryCapture& q = plan.queries[i];
    if (q.limited != LimitedView::None) continue;
    const int64_t d = matching_db_view(plan, q);
    if (d < 0) continue;
    row.push_back(labelled(out / "database" / plan.db[size_t(d)].image, "database", scale));
    row.push_back(labelled(out / "queries" / q.image, "query", scale));
    if (++pairs % 2 == 0) {
      cv::Mat r;
      cv::hconcat(row, r);
      rows.push_back(r);
      row.clear();
    }
  }
  std::vector<cv::Mat> limited;
  for (const auto& q : plan.queries) {
    if (q.limited == LimitedView::None || limited.size() == 4) continue;
    limited.push_back(labelled(out / "queries" / q.image, to_string(q.limited), scale));
  }
  if (limited.size() == 4) {
    cv::Mat r;
    cv::hconcat(limited, r);
    rows.push_back(r);
  }
  if (rows.empty()) return;
  cv::Mat sheet;
  cv::vconcat(rows, sheet);
  std::vector<uint8_t> jpeg;
  cv::imencode(".png", sheet, jpeg);
  write_bytes(file, jpeg);
}

// The preset named in the options, with the options' image size and counts
// applied; throws StunError on invalid ones.
SynthPreset preset_for(const SynthOptions& opt) {
  SynthPreset preset = preset_by_name(opt.preset);
  if (opt.width < 0) throw StunError("--size must be a positive number of pixels");
  if (opt.width > 0) {
    if (opt.width < 16 || opt.width > 4096) {
      throw StunError("--size " + std::to_string(opt.width) + " is outside 16..4096 pixels");
    }
    preset.width = opt.width;
    preset.height = std::max(12, opt.width * 3 / 4);
  }
  if (opt.db_per_split < 0 || opt.queries_per_split < 0) throw StunError("counts must be positive");
  if (opt.db_per_split > 0) preset.db_per_split = opt.db_per_split;
  if (opt.queries_per_split > 0) preset.queries_per_split = opt.queries_per_split;
  return preset;
}

// Registers a structure file to be written under a pending name (and put in
// place at the end); returns the pending name.
fs::path pending_name(std::vector<std::pair<fs::path, fs::path>>& pending,
                      const fs::path& structure_dir, const std::string& file) {
  const fs::path final_path = structure_dir / file;
  pending.emplace_back(structure_dir / ("." + file + ".pending"), final_path);
  return pending.back().first;
}

// One split: renders its database and query images in parallel (keeping a
// grey thumbnail of each), scores the raw-pixel baseline, and writes its
// structure files under pending names; returns its summary.
SplitSummary render_split(const City& city, SplitPlan& plan, const SynthOptions& opt, int threads,
                          const JobContext& ctx, const fs::path& structure_dir,
                          std::vector<std::pair<fs::path, fs::path>>& pending) {
  const std::string& split = plan.region.name;
  fs::create_directories(opt.out / "database" / split);
  fs::create_directories(opt.out / "queries" / split);
  MatrixF db_thumbs(int64_t(plan.db.size()), 256), q_thumbs(int64_t(plan.queries.size()), 256);
  parallel_for_each(int64_t(plan.db.size()), threads, "database " + split, ctx, [&](int64_t i) {
    const DbCapture& c = plan.db[size_t(i)];
    const std::vector<uint8_t> jpeg = capture_database_image(city, c);
    const auto t = grey_thumbnail(cv::imdecode(jpeg, cv::IMREAD_COLOR), 16);
    std::copy(t.begin(), t.end(), db_thumbs.row(i));
    write_bytes(opt.out / "database" / c.image, jpeg);
  });
  parallel_for_each(int64_t(plan.queries.size()), threads, "queries " + split, ctx, [&](int64_t i) {
    QueryCapture& q = plan.queries[size_t(i)];
    const std::vector<uint8_t> jpeg = capture_query_image(city, q);
    const auto t = grey_thumbnail(cv::imdecode(jpeg, cv::IMREAD_COLOR), 16);
    std::copy(t.begin(), t.end(), q_thumbs.row(i));
    write_bytes(opt.out / "queries" / q.image, jpeg);
  });

  SplitSummary s;
  s.name = split;
  s.num_db = int64_t(plan.db.size());
  s.num_queries = int64_t(plan.queries.size());
  for (const auto& q : plan.queries) s.limited_view += q.limited != LimitedView::None;
  const PlaceDataset d = split_dataset(plan, opt.out);
  const Positives pos = positives_within_radius(d.utm_db, d.utm_q, 10.0);
  const std::vector<int64_t> evaluated = evaluated_queries(pos);
  s.with_positive_10m = double(evaluated.size()) / double(std::max<int64_t>(1, s.num_queries));
  KnnOptions ko;
  ko.k = 1;
  const Retrieval r = knn_search(db_thumbs, q_thumbs, ko);
  s.pixel_recall1 = evaluated.empty() ? 0.0 : recall_at(r, pos, evaluated, 1);

  const std::string stem = std::string(kDatasetName) + "_" + split;
  write_text_atomically(pending_name(pending, structure_dir, stem + "_queries.csv"),
                        query_csv(plan));
  write_text_atomically(pending_name(pending, structure_dir, stem + "_database.csv"),
                        database_csv(plan));
  s.structure_file = structure_dir / (stem + ".mat");
  write_structure_file(pending_name(pending, structure_dir, stem + ".mat"), d);
  if (split == "test") write_sample_sheet(plan, opt.out, opt.out / "samples_test.png");
  return s;
}

// The dataset's manifest: generator, preset and seed, image and city size,
// UTM offset, view angles, folders, and each split's summary.
nlohmann::ordered_json manifest(const SynthOptions& opt, const SynthPreset& preset,
                                const SynthSummary& summary) {
  nlohmann::ordered_json m;
  m["generator"] = kGeneratorVersion;
  m["dataset"] = kDatasetName;
  m["preset"] = preset.name;
  m["seed"] = opt.seed;
  m["image_size"] = {preset.width, preset.height};
  m["hfov_deg"] = preset.hfov * 180.0 / kPi;
  m["city_m"] = {preset.city_width_m, preset.city_height_m};
  m["utm_offset"] = {kUtmEast, kUtmNorth};
  m["yaws"] = preset.yaws;
  m["pitches"] = preset.pitches;
  m["database_root"] = "database";
  m["query_root"] = "queries";
  for (const auto& s : summary.splits) {
    m["splits"][s.name] = {{"structure", "structure/" + s.structure_file.filename().string()},
                           {"database_images", s.num_db},
                           {"queries", s.num_queries},
                           {"limited_view_queries", s.limited_view},
                           {"queries_with_positive_10m", s.with_positive_10m},
                           {"pixel_baseline_recall@1", s.pixel_recall1}};
  }
  return m;
}

}  // namespace

bool synth_dataset_complete(const fs::path& dir) {
  std::error_code ec;
  return fs::is_regular_file(dir / "manifest.json", ec);
}

SynthSummary run_synth(const SynthOptions& opt, const JobContext& ctx) {
  const auto t0 = std::chrono::steady_clock::now();
  SynthPreset preset = preset_for(opt);
  if (opt.out.empty()) throw StunError("synth: an output folder is needed (--out DIR)");
  check_writable(opt.out);
  const int threads = opt.threads > 0 ? opt.threads : thread_count();

  CityParams cp;
  cp.seed = opt.seed;
  cp.width_m = preset.city_width_m;
  cp.height_m = preset.city_height_m;
  ctx.report("city", 0, 1);
  const auto city = City::generate(cp);
  std::vector<SplitPlan> plans = plan_captures(*city, preset, opt.seed);

  SynthSummary summary;
  summary.preset = preset;
  summary.seed = opt.seed;
  const fs::path structure_dir = opt.out / "structure";
  fs::create_directories(structure_dir);
  // Until every split is rendered the folder is not a dataset: a previous
  // run's manifest and structure files go first, the new ones are written
  // under pending names and put in place together at the end, the manifest
  // last. A killed run leaves images but no structure file that looks whole.
  std::error_code ec;
  fs::remove(opt.out / "manifest.json", ec);
  for (const SplitPlan& plan : plans) {
    const std::string stem = std::string(kDatasetName) + "_" + plan.region.name;
    for (const char* suffix : {".mat", "_queries.csv", "_database.csv"}) {
      fs::remove(structure_dir / (stem + suffix), ec);
      fs::remove(structure_dir / ("." + stem + suffix + ".pending"), ec);  // a killed run's
    }
  }
  remove_stale_temporaries(structure_dir);
  remove_stale_temporaries(opt.out);
  std::vector<std::pair<fs::path, fs::path>> pending;  // (written, final)
  // A failure (a full disk, Ctrl-C) takes the pending files with it.
  struct PendingGuard {
    std::vector<std::pair<fs::path, fs::path>>& files;
    bool done = false;
    ~PendingGuard() {
      std::error_code e;
      if (!done)
        for (const auto& f : files) fs::remove(f.first, e);
    }
  } guard{pending};
  for (SplitPlan& plan : plans)
    summary.splits.push_back(render_split(*city, plan, opt, threads, ctx, structure_dir, pending));

  const nlohmann::ordered_json m = manifest(opt, preset, summary);
  ctx.check_stop();
  for (const auto& [written, final_path] : pending) {
    fs::rename(written, final_path, ec);
    if (ec) throw StunError(final_path.string() + ": cannot write: " + ec.message());
  }
  guard.done = true;
  write_text_atomically(opt.out / "manifest.json", json_text(m, 2) + "\n");
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return summary;
}

}  // namespace stun::synth
