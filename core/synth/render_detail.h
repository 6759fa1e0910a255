#pragma once
// Internal to the renderer, which is four files: render.cpp renders a view
// column by column (walls and their facades, ground, sky), render_light.cpp
// sets a view up (camera frame, light, sky and fog) and casts the buildings'
// shadows, render_ground.cpp colours the ground (roads and their markings,
// sidewalks, parks, plazas), render_sprites.cpp gathers and draws the
// billboard objects. What more than one of them uses is here.

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "core/synth/city_impl.h"
#include "core/synth/render.h"
#include "core/synth/sprites.h"

namespace stun::synth::procgen::render_detail {

// Everything fixed for one view: camera frame, light, sky and fog.
struct View {
  const City::Impl* city;
  double cx, cy;
  float camz;
  int W, H;
  float f;        // focal length, pixels
  float horizon;  // image row of the horizon (pitch shifts it)
  double fx, fy;  // forward
  double rx, ry;  // right
  // Light.
  Rgb ambient, sun;
  float sun_sx, sun_sy, sin_el, cos_el, tan_el;
  bool sun_up, shadows;
  float night;  // 0 day .. 1 dark: how much light sources show
  float season;
  // Sky and fog.
  Rgb zenith, horizon_sky, fog;
  Rgb glow;
  float sun_az, sun_el;
  float fog_k;
  float clouds;
  uint32_t sky_seed;
};

// v in (0, 1) here, so adding 0.5 rounds to nearest as lround would, without
// its call per channel (and the synthetic city's bytes stay as they are).
inline uint8_t to_u8(float v) {
  // NOLINTNEXTLINE(bugprone-incorrect-roundings)
  return v <= 0.f ? 0 : v >= 1.f ? 255 : uint8_t(v * 255.f + 0.5f);
}

inline void put(uint8_t* px, Rgb c) {
  px[0] = to_u8(c.b);
  px[1] = to_u8(c.g);
  px[2] = to_u8(c.r);
}

// The height below which (x, y) is in the buildings' shadow, and the view of
// a camera under some conditions, render_light.cpp.
float shadow_top(const View& v, float x, float y);
View make_view(const City::Impl& c, const Camera& cam, const Conditions& cond);

// The colour of the ground at (gx, gy) before lighting, for a pixel footprint
// of lat metres across the view ray and dep along it, render_ground.cpp.
Rgb ground_albedo(const View& v, float gx, float gy, float lat, float dep);

// A billboard object to draw, and the drawing of them (gather the city's
// sprites and the transients in view, then draw far to near against the
// depth buffer), render_sprites.cpp.
struct Draw {
  float D;    // forward depth
  float sx;   // screen column of the centre line
  float hwp;  // half width, pixels
  SpriteView view;
  PixelLabel label;
  Rgb lit;  // light on it
  float fog;
};

void gather_sprites(const View& v, const std::vector<Transient>& transients,
                    std::vector<Draw>& out);
void draw_sprites(const View& v, std::vector<Draw>& draws, std::vector<float>& depth,
                  cv::Mat& image, cv::Mat& labels);

}  // namespace stun::synth::procgen::render_detail
