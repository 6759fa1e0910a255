#include "core/synth/capture.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/eval/histogram_spread.h"
#include "core/synth/rng.h"
#include "core/util/error.h"

namespace stun::synth {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kSplitGap_m = 40.0;  // street length left out between splits

double wrap_angle(double a) {
  a = std::fmod(a, 2 * kPi);
  return a < 0 ? a + 2 * kPi : a;
}

// A point on the streets of one region: a segment and a distance along it.
struct StreetPoint {
  double x, y, dir;  // position and street direction (radians)
};

// The parts of the street centrelines inside a region, for sampling.
struct RegionStreets {
  struct Piece {
    double x0, y0, x1, y1, len, dir;
  };
  std::vector<Piece> pieces;
  double total = 0;

  RegionStreets(const City& city, const SplitRegion& r) {
    for (const auto& s : city.streets()) {
      double x0 = s.x0, y0 = s.y0, x1 = s.x1, y1 = s.y1;
      // Clip the segment to the region's x range.
      if (std::max(x0, x1) < r.x_min || std::min(x0, x1) > r.x_max) continue;
      auto clip = [&](double& xa, double& ya, double xb, double yb) {
        double lo = r.x_min, hi = r.x_max;
        if (xa < lo || xa > hi) {
          const double xt = xa < lo ? lo : hi;
          if (xb != xa) ya = ya + (yb - ya) * (xt - xa) / (xb - xa);
          xa = xt;
        }
      };
      clip(x0, y0, x1, y1);
      clip(x1, y1, x0, y0);
      const double len = std::hypot(x1 - x0, y1 - y0);
      if (len < 1.0) continue;
      pieces.push_back({x0, y0, x1, y1, len, std::atan2(y1 - y0, x1 - x0)});
      total += len;
    }
  }

  StreetPoint at(double s) const {  // s in [0, total)
    for (const auto& p : pieces) {
      if (s < p.len) {
        const double t = s / p.len;
        return {p.x0 + t * (p.x1 - p.x0), p.y0 + t * (p.y1 - p.y0), p.dir};
      }
      s -= p.len;
    }
    const auto& p = pieces.back();
    return {p.x1, p.y1, p.dir};
  }
};

std::string db_name(const std::string& split, int64_t place, int yaw, int pitch, int pitches) {
  char buf[96];
  if (pitches > 1) {
    std::snprintf(buf, sizeof buf, "%s/%06lld_pitch%d_yaw%02d.jpg", split.c_str(), (long long)place,
                  pitch + 1, yaw + 1);
  } else {
    std::snprintf(buf, sizeof buf, "%s/%06lld_yaw%02d.jpg", split.c_str(), (long long)place,
                  yaw + 1);
  }
  return buf;
}

std::string query_name(const std::string& split, int64_t i) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%s/%06lld.jpg", split.c_str(), (long long)i);
  return buf;
}

Camera base_camera(const SynthPreset& p) {
  Camera c;
  c.width = p.width;
  c.height = p.height;
  c.hfov = p.hfov;
  return c;
}

uint32_t vehicle_colour(Rng& rng) {
  static const uint32_t palette[] = {0xf0f0f0, 0x202020, 0x8a8f96, 0xb02a2a, 0x1f4f9a,
                                     0x2e6b3a, 0xd9c24a, 0x6b4a2e, 0x5a2d82, 0xcfd6de};
  return palette[rng.below(sizeof palette / sizeof palette[0])];
}

// Transient vehicles and pedestrians in front of a query camera.
void add_transients(const Camera& cam, Rng& rng, std::vector<Transient>& out) {
  const int n = int(rng.below(4));  // 0..3
  for (int i = 0; i < n; ++i) {
    Transient t;
    const double dist = rng.uniform(4.0, 22.0);
    const double side = rng.uniform(-0.45, 0.45) * cam.hfov;
    t.x = cam.x + dist * std::cos(cam.heading + side);
    t.y = cam.y + dist * std::sin(cam.heading + side);
    t.heading = cam.heading + (rng.chance(0.5) ? 0.0 : kPi / 2);
    if (rng.chance(0.4)) {
      t.kind = Transient::Kind::Pedestrian;
      t.width = rng.uniform(0.45, 0.7);
      t.height = rng.uniform(1.55, 1.9);
      t.colour = vehicle_colour(rng);
    } else {
      const double r = rng.uniform();
      t.kind =
          r < 0.7 ? Transient::Kind::Car : (r < 0.9 ? Transient::Kind::Van : Transient::Kind::Bus);
      t.width = t.kind == Transient::Kind::Car ? rng.uniform(1.7, 4.4) : rng.uniform(2.2, 8.0);
      t.height = t.kind == Transient::Kind::Car   ? rng.uniform(1.4, 1.6)
                 : t.kind == Transient::Kind::Van ? rng.uniform(2.0, 2.6)
                                                  : rng.uniform(2.9, 3.3);
      t.colour = vehicle_colour(rng);
    }
    out.push_back(t);
  }
}

// Query conditions: time of day, haze, season, and camera effects.
void sample_conditions(QueryCapture& q, Rng& rng) {
  Conditions& c = q.conditions;
  c.sun_elevation = rng.uniform(0.2, 1.2);
  // The sun moves with the time of day: east in the morning, west at dusk.
  c.sun_azimuth = Conditions{}.sun_azimuth + rng.uniform(-0.8, 0.8);
  const double low = std::max(0.0, 1.0 - c.sun_elevation / 0.5);  // 1 at the horizon
  c.light = std::clamp(1.0 - 0.4 * low + rng.uniform(-0.1, 0.1), 0.5, 1.15);
  c.colour_temperature = std::clamp(0.7 * low + rng.uniform(-0.25, 0.2), -1.0, 1.0);
  c.haze = rng.chance(0.25) ? rng.uniform(0.1, 0.55) : 0.0;
  c.season = rng.uniform();
  c.shadows = true;
  q.exposure = rng.uniform(0.8, 1.25);
  q.contrast = rng.uniform(0.7, 1.1);
  const double scale = q.camera.width / 128.0;  // effects scale with resolution
  q.blur_sigma = rng.chance(0.25) ? rng.uniform(0.4, 1.3) * scale : 0.0;
  q.noise_sigma = rng.uniform(0.0, 6.0);
  q.jpeg_quality = int(rng.uniform(45.0, 95.0));
  q.noise_seed = rng.next();
}

// Turns `q` into a limited-view query: facing a close wall (plain or not) or
// a vehicle filling the frame. Keeps the position when nothing fits.
void make_limited_view(const City& city, QueryCapture& q, const StreetPoint& sp, Rng& rng) {
  const double r = rng.uniform();
  if (r < 0.3) {
    q.limited = LimitedView::Vehicle;
    Transient t;
    t.kind = rng.chance(0.5) ? Transient::Kind::Van : Transient::Kind::Bus;
    const double dist = rng.uniform(1.8, 3.2);
    t.x = q.camera.x + dist * std::cos(q.camera.heading);
    t.y = q.camera.y + dist * std::sin(q.camera.heading);
    t.heading = q.camera.heading + kPi / 2;
    t.width = rng.uniform(6.0, 10.0);
    t.height = t.kind == Transient::Kind::Bus ? 3.2 : 2.5;
    t.colour = vehicle_colour(rng);
    q.transients.push_back(t);
    return;
  }
  const bool want_plain = r >= 0.65;
  // Look sideways from the street towards the buildings; try a few spots.
  for (int attempt = 0; attempt < 8; ++attempt) {
    const double side = (attempt + (rng.chance(0.5) ? 1 : 0)) % 2 ? kPi / 2 : -kPi / 2;
    const double along = rng.uniform(-6.0, 6.0);
    const double x = sp.x + along * std::cos(sp.dir), y = sp.y + along * std::sin(sp.dir);
    FacadeView f;
    if (!city.nearest_facade(x, y, sp.dir + side, 30.0, f)) continue;
    if (want_plain && !f.plain && attempt < 7) continue;
    q.camera.x = f.x;
    q.camera.y = f.y;
    q.camera.heading = wrap_angle(f.heading + rng.uniform(-0.15, 0.15));
    q.limited = f.plain ? LimitedView::PlainFacade : LimitedView::CloseWall;
    q.transients.clear();
    return;
  }
}

cv::Mat effects(const cv::Mat& img, const QueryCapture& q) {
  cv::Mat f;
  img.convertTo(f, CV_32FC3);
  const cv::Scalar mean = cv::mean(f);
  const double grey = (mean[0] + mean[1] + mean[2]) / 3.0;
  f = (f - cv::Scalar::all(grey)) * q.contrast + cv::Scalar::all(grey);
  f *= q.exposure;
  if (q.blur_sigma > 0.05) cv::GaussianBlur(f, f, cv::Size(0, 0), q.blur_sigma);
  if (q.noise_sigma > 0.0) {
    Rng rng(q.noise_seed);
    for (int y = 0; y < f.rows; ++y) {
      float* p = f.ptr<float>(y);
      for (int x = 0; x < f.cols * 3; ++x) p[x] += float(q.noise_sigma * rng.normal());
    }
  }
  cv::Mat out;
  f.convertTo(out, CV_8UC3);  // saturating
  return out;
}

std::vector<uint8_t> encode_jpeg(const cv::Mat& img, int quality) {
  std::vector<uint8_t> buf;
  if (!cv::imencode(".jpg", img, buf, {cv::IMWRITE_JPEG_QUALITY, quality})) {
    throw StunError("synth: JPEG encoding failed");
  }
  return buf;
}

}  // namespace

SynthPreset preset_by_name(const std::string& name) {
  SynthPreset p;
  p.name = name;
  if (name == "tiny") {
    p.width = 96, p.height = 72;
    p.city_width_m = 420, p.city_height_m = 240;
    p.yaws = 4;
    p.db_per_split = 240;
    p.queries_per_split = 120;
  } else if (name == "demo") {
    // defaults above
  } else if (name == "pitts30k") {
    p.width = 640, p.height = 480;
    p.city_width_m = 2400, p.city_height_m = 1500;
    p.yaws = 12;
    p.pitches = 2;
    p.db_per_split = 10000;
    p.queries_per_split = 7000;
  } else {
    throw StunError("unknown synth preset '" + name + "' (use tiny, demo or pitts30k)");
  }
  return p;
}

std::vector<std::string> preset_names() { return {"tiny", "demo", "pitts30k"}; }

std::vector<SplitRegion> split_regions(const CityParams& city) {
  const double w = (city.width_m - 2 * kSplitGap_m) / 3.0;
  return {{"train", 0.0, w},
          {"val", w + kSplitGap_m, 2 * w + kSplitGap_m},
          {"test", 2 * w + 2 * kSplitGap_m, city.width_m}};
}

const char* to_string(LimitedView v) {
  switch (v) {
    case LimitedView::None:
      return "none";
    case LimitedView::CloseWall:
      return "close-wall";
    case LimitedView::PlainFacade:
      return "plain-facade";
    case LimitedView::Vehicle:
      return "vehicle";
  }
  return "?";
}

std::vector<SplitPlan> plan_captures(const City& city, const SynthPreset& preset, uint64_t seed) {
  std::vector<SplitPlan> plans;
  uint64_t split_id = 0;
  for (const SplitRegion& region : split_regions(city.params())) {
    SplitPlan plan;
    plan.region = region;
    Rng rng(hash_combine(seed, 1000 + split_id++));
    const RegionStreets streets(city, region);
    if (streets.pieces.empty()) {
      throw StunError("synth: the " + region.name +
                      " part of the city has no streets; make the city larger");
    }
    // Database: places spaced evenly along the streets, every yaw and pitch.
    const int64_t per_place = int64_t(preset.yaws) * preset.pitches;
    const int64_t places = std::max<int64_t>(1, preset.db_per_split / per_place);
    const double spacing = streets.total / double(places);
    for (int64_t i = 0; i < places; ++i) {
      const StreetPoint sp = streets.at((double(i) + 0.5) * spacing);
      const double lateral = rng.uniform(-1.5, 1.5);
      // Yaws start along the street, as panoramas cut from a car heading do.
      const double yaw0 = rng.uniform(-0.05, 0.05);
      for (int pitch = 0; pitch < preset.pitches; ++pitch) {
        for (int yaw = 0; yaw < preset.yaws; ++yaw) {
          DbCapture c;
          c.place = i;
          c.camera = base_camera(preset);
          c.camera.x = sp.x - lateral * std::sin(sp.dir);
          c.camera.y = sp.y + lateral * std::cos(sp.dir);
          c.camera.heading = wrap_angle(sp.dir + yaw0 + 2 * kPi * yaw / preset.yaws);
          c.camera.pitch = pitch == 0 ? 0.03 : 0.35;
          c.image = db_name(region.name, i, yaw, pitch, preset.pitches);
          plan.db.push_back(c);
        }
      }
    }
    // Queries: other positions and headings, other conditions.
    for (int64_t i = 0; i < preset.queries_per_split; ++i) {
      QueryCapture q;
      q.image = query_name(region.name, i);
      q.camera = base_camera(preset);
      const StreetPoint sp = streets.at(rng.uniform(0.0, streets.total));
      // Within the travel lanes: parked cars take the outer ~2 m of the road.
      const double lateral = rng.uniform(-1.8, 1.8);
      q.camera.x = sp.x - lateral * std::sin(sp.dir);
      q.camera.y = sp.y + lateral * std::cos(sp.dir);
      // One of the database yaws of the street, off by up to ~15 degrees.
      q.camera.heading =
          wrap_angle(sp.dir + 2 * kPi * double(rng.below(uint64_t(preset.yaws))) / preset.yaws +
                     rng.uniform(-0.17, 0.17));
      q.camera.pitch = rng.uniform(0.0, 0.07);
      sample_conditions(q, rng);
      if (rng.chance(preset.limited_view_share)) {
        make_limited_view(city, q, sp, rng);
      } else {
        add_transients(q.camera, rng, q.transients);
      }
      plan.queries.push_back(std::move(q));
    }
    plans.push_back(std::move(plan));
  }
  return plans;
}

std::vector<uint8_t> capture_database_image(const City& city, const DbCapture& c) {
  const RenderOutput r = render_view(city, c.camera, Conditions{});
  return encode_jpeg(r.image, 92);
}

std::vector<uint8_t> capture_query_image(const City& city, QueryCapture& q) {
  const RenderOutput r = render_view(city, q.camera, q.conditions, q.transients);
  const double pixels = double(r.labels.total());
  q.occluded_fraction =
      double(cv::countNonZero(r.labels == uint8_t(PixelLabel::Transient))) / pixels;
  q.view_openness =
      double(cv::countNonZero(r.labels == uint8_t(PixelLabel::DistinctiveFacade))) / pixels;
  std::vector<uint8_t> jpeg = encode_jpeg(effects(r.image, q), q.jpeg_quality);
  q.histogram_spread = histogram_spread(cv::imdecode(jpeg, cv::IMREAD_COLOR));
  return jpeg;
}

}  // namespace stun::synth
