// Rendering, part 2 of 4 (render_detail.h): the set-up of one view (camera
// frame, light, sky and fog colours) and the shadows of the buildings in it.

#include <algorithm>
#include <cmath>

#include "core/synth/render_detail.h"

namespace stun::synth::procgen::render_detail {

// The height below which a point is in the shadow of the buildings along its
// street: the sun ray from (x, y) towards the sun meets the first building
// line along x and along y (precomputed distances); a building there of
// height H at horizontal distance t shades everything below H - t tan(el).
float shadow_top(const View& v, float x, float y) {
  const City::Impl& c = *v.city;
  const int ix = int(std::floor(x / kCell)), iy = int(std::floor(y / kCell));
  if (ix < 0 || iy < 0 || ix >= c.nx || iy >= c.ny) return -1e9f;
  const size_t k = size_t(iy) * c.nx + ix;
  float best = -1e9f;
  const float sx = v.sun_sx, sy = v.sun_sy;
  if (std::fabs(sy) > 0.02f) {
    const int d = sy > 0 ? c.dist[2][k] : c.dist[3][k];
    if (d > 0 && d < 255) {
      const float line = sy > 0 ? float(iy + d) * kCell : float(iy - d + 1) * kCell;
      const float t = (line - y) / sy;
      const uint32_t o = c.occ_at_m(x + t * sx, line + (sy > 0 ? 0.25f : -0.25f));
      if (o) best = std::max(best, c.buildings[o - 1].height - t * v.tan_el);
    }
  }
  if (std::fabs(sx) > 0.02f) {
    const int d = sx > 0 ? c.dist[0][k] : c.dist[1][k];
    if (d > 0 && d < 255) {
      const float line = sx > 0 ? float(ix + d) * kCell : float(ix - d + 1) * kCell;
      const float t = (line - x) / sx;
      const uint32_t o = c.occ_at_m(line + (sx > 0 ? 0.25f : -0.25f), y + t * sy);
      if (o) best = std::max(best, c.buildings[o - 1].height - t * v.tan_el);
    }
  }
  return best;
}

View make_view(const City::Impl& c, const Camera& cam, const Conditions& cond) {
  View v;
  v.city = &c;
  v.cx = cam.x;
  v.cy = cam.y;
  v.camz = float(cam.z);
  v.W = cam.width;
  v.H = cam.height;
  v.f = float(0.5 * cam.width / std::tan(0.5 * cam.hfov));
  v.horizon = float(0.5 * cam.height + v.f * std::tan(cam.pitch));
  v.fx = std::cos(cam.heading);
  v.fy = std::sin(cam.heading);
  v.rx = std::sin(cam.heading);
  v.ry = -std::cos(cam.heading);

  const float el = float(cond.sun_elevation), az = float(cond.sun_azimuth);
  v.sun_el = el;
  v.sun_az = az;
  v.sin_el = std::sin(std::max(el, 0.f));
  v.cos_el = std::cos(std::max(el, 0.f));
  v.sun_up = el > 0.01f;
  v.tan_el = v.sun_up ? std::tan(el) : 1e3f;
  v.sun_sx = std::cos(az);
  v.sun_sy = std::sin(az);
  v.shadows = cond.shadows;
  v.season = clampf(float(cond.season), 0.f, 1.f);

  const float light = std::max(0.f, float(cond.light));
  const float ct = clampf(float(cond.colour_temperature), -1.f, 1.f);
  const Rgb tint = {1.f + 0.16f * ct, 1.f + 0.02f * ct, 1.f - 0.22f * ct};
  const float warm = 1.f - smoothstepf(0.05f, 0.6f, el);
  const float sun_strength = 0.78f * smoothstepf(0.0f, 0.12f, el);
  v.sun =
      mix(Rgb{1.0f, 0.96f, 0.9f}, Rgb{1.0f, 0.62f, 0.36f}, warm) * (sun_strength * light) * tint;
  v.ambient = mix(Rgb{0.50f, 0.53f, 0.59f}, Rgb{0.36f, 0.36f, 0.46f}, warm) * light * tint;
  v.night = clampf((0.85f - light) / 0.6f, 0.f, 1.f);

  const float haze = clampf(float(cond.haze), 0.f, 1.f);
  const float day = smoothstepf(0.02f, 0.5f, el);
  Rgb zen = mix(Rgb{0.16f, 0.20f, 0.38f}, Rgb{0.25f, 0.45f, 0.80f}, day);
  Rgb hor = mix(Rgb{0.92f, 0.58f, 0.38f}, Rgb{0.72f, 0.80f, 0.90f}, day);
  const Rgb grey = {0.78f, 0.78f, 0.80f};
  hor = mix(hor, grey, 0.85f * haze);
  zen = mix(zen, grey * 0.95f, 0.7f * haze);
  const float sky_light = 0.3f + 0.7f * std::min(light, 1.2f);
  v.zenith = zen * sky_light * tint;
  v.horizon_sky = hor * sky_light * tint;
  v.glow = Rgb{1.0f, 0.72f, 0.42f} * ((0.12f + 0.5f * warm) * (1.f - 0.7f * haze) * sky_light);
  v.fog = mix(v.horizon_sky, v.zenith, 0.15f);
  v.fog_k = 0.0012f + 0.028f * std::pow(haze, 1.3f);
  v.clouds = clampf(float(cond.clouds), 0.f, 1.f);
  v.sky_seed = c.sky_seed;
  return v;
}

}  // namespace stun::synth::procgen::render_detail
