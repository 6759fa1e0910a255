#pragma once
// What the synthetic benchmark photographs: database views along the streets
// of each split under clear conditions, and queries at other positions and
// headings under other conditions (time of day, haze, season, transient
// occluders, camera effects), a share of them with a limited scene view.

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/synth/city.h"
#include "core/synth/render.h"

namespace stun::synth {

struct SynthPreset {
  std::string name;
  int width = 128, height = 96;  // image size in pixels
  double city_width_m = 900, city_height_m = 540;
  int yaws = 6;                 // database headings per place
  int pitches = 1;              // database pitches per place (0, then up)
  int64_t db_per_split = 3000;  // target database images per split
  int64_t queries_per_split = 1500;
  double limited_view_share = 0.12;  // queries facing a close wall or a vehicle
  double hfov = 1.15;                // radians
};

// "tiny", "demo" or "pitts30k"; throws StunError naming the known ones.
SynthPreset preset_by_name(const std::string& name);
std::vector<std::string> preset_names();

// Disjoint parts of the city along x: train, val, test, with a gap between
// them so no test place is seen in training.
struct SplitRegion {
  std::string name;
  double x_min = 0, x_max = 0;
};
std::vector<SplitRegion> split_regions(const CityParams& city);

enum class LimitedView : uint8_t { None, CloseWall, PlainFacade, Vehicle };
const char* to_string(LimitedView v);

struct DbCapture {
  std::string image;  // relative to the database root
  Camera camera;
  int64_t place = 0;  // index of the capture position within the split
};

// A query's capture parameters and, after rendering, its measured nuisances.
struct QueryCapture {
  std::string image;  // relative to the query root
  Camera camera;
  Conditions conditions;
  std::vector<Transient> transients;
  LimitedView limited = LimitedView::None;
  double exposure = 1.0;     // multiplies pixel values after rendering
  double contrast = 1.0;     // scales deviations from the mean grey
  double blur_sigma = 0.0;   // Gaussian blur, pixels
  double noise_sigma = 0.0;  // Gaussian sensor noise, grey levels
  int jpeg_quality = 92;
  uint64_t noise_seed = 0;
  // Measured on the rendered image:
  double occluded_fraction = 0.0;  // pixels showing transient objects
  double view_openness = 0.0;      // pixels showing distinctive facade detail
  double histogram_spread = 0.0;   // HS of the saved (JPEG-decoded) image
};

struct SplitPlan {
  SplitRegion region;
  std::vector<DbCapture> db;
  std::vector<QueryCapture> queries;
};

// Deterministic from the city and the seed.
std::vector<SplitPlan> plan_captures(const City& city, const SynthPreset& preset, uint64_t seed);

// Renders a database view and encodes it as JPEG (quality 92).
std::vector<uint8_t> capture_database_image(const City& city, const DbCapture& c);

// Renders a query with its conditions and camera effects, encodes it as
// JPEG at its quality and fills the measured nuisances of `q`.
std::vector<uint8_t> capture_query_image(const City& city, QueryCapture& q);

}  // namespace stun::synth
