// Rendering, part 3 of 4 (render_detail.h): the colour of the ground: roads
// and their markings, sidewalks and kerbs, parks, plazas and courtyards.

#include <algorithm>
#include <cmath>

#include "core/synth/render_detail.h"

namespace stun::synth::procgen::render_detail {
namespace {

// Box-filtered coverage of a band |d| < half seen with pixel footprint px.
inline float band(float d, float half, float px) {
  px = std::max(px, 1e-3f);
  return clampf((half + 0.5f * px - std::fabs(d)) / px, 0.f, 1.f);
}

Rgb grass_colour(float season) {
  const Rgb summer = {0.30f, 0.42f, 0.16f}, autumn = {0.44f, 0.41f, 0.18f},
            winter = {0.42f, 0.40f, 0.32f};
  return season <= 0.5f ? mix(summer, autumn, season * 2.f)
                        : mix(autumn, winter, (season - 0.5f) * 2.f);
}

// Road markings at a road point: centre lines, lane lines, crossings.
// Returns the coverage of paint; colour in `paint`.
float road_marking(const City::Impl& c, float gx, float gy, int ix, int iy, float lat, float dep,
                   Rgb& paint) {
  const int iv = c.near_v[size_t(ix)], ih = c.near_h[size_t(iy)];
  const float dx = gx - c.vx[size_t(iv)], dy = gy - c.hy[size_t(ih)];
  const bool on_v = std::fabs(dx) <= c.vrhw[size_t(iv)];
  const bool on_h = std::fabs(dy) <= c.hrhw[size_t(ih)];
  if (on_v && on_h) return 0.f;
  const Rgb white = {0.86f, 0.86f, 0.82f}, yellow = {0.85f, 0.70f, 0.18f};
  const float dash_blur = smoothstepf(1.0f, 3.5f, dep);
  const int nh = int(c.hy.size()), nv = int(c.vx.size());
  // Along the street: coordinate `a` along it, `d` across it from the centre.
  float a, d, rhw, cross_d, cross_hw, cross_rhw;
  bool wide, crossing_exists;
  if (on_v) {
    a = gy;
    d = dx;
    rhw = c.vrhw[size_t(iv)];
    wide = c.vwide[size_t(iv)];
    cross_d = std::fabs(dy);
    cross_hw = c.hhw[size_t(ih)];
    cross_rhw = c.hrhw[size_t(ih)];
    crossing_exists = (iv > 0 && c.hseg[size_t(ih) * (nv - 1) + iv - 1]) ||
                      (iv < nv - 1 && c.hseg[size_t(ih) * (nv - 1) + iv]);
  } else if (on_h) {
    a = gx;
    d = dy;
    rhw = c.hrhw[size_t(ih)];
    wide = c.hwide[size_t(ih)];
    cross_d = std::fabs(dx);
    cross_hw = c.vhw[size_t(iv)];
    cross_rhw = c.vrhw[size_t(iv)];
    crossing_exists = (ih > 0 && c.vseg[size_t(iv) * (nh - 1) + ih - 1]) ||
                      (ih < nh - 1 && c.vseg[size_t(iv) * (nh - 1) + ih]);
  } else {
    return 0.f;
  }
  if (cross_d <= cross_hw) {
    // Zebra crossing in the band where the sidewalks meet.
    if (!crossing_exists) return 0.f;
    if (cross_d < cross_rhw + 0.6f || cross_d > cross_hw - 0.4f) return 0.f;
    if (std::fabs(d) > rhw - 0.4f) return 0.f;
    const float stripe = fracf((d + 50.25f) / 1.0f) < 0.5f ? 1.f : 0.f;
    paint = white;
    return lerpf(stripe, 0.5f, smoothstepf(0.3f, 0.9f, lat));
  }
  if (cross_d <= cross_hw + 1.2f && cross_d > cross_hw + 0.5f && crossing_exists) {
    // Stop line on the approaching lane (right-hand traffic).
    const bool approaching = (on_v ? (dy < 0) == (d > 0) : (dx < 0) == (d < 0));
    if (approaching && std::fabs(d) > 0.3f && std::fabs(d) < rhw - 0.3f) {
      paint = white;
      return 1.f;
    }
  }
  if (wide) {
    const float cov = std::max(band(std::fabs(d) - 0.17f, 0.07f, lat), 0.f);
    if (cov > 0.f) {
      paint = yellow;
      return cov;
    }
    const float lane = 0.5f * rhw;
    const float dash = lerpf(fracf(a / 6.f) < 0.45f ? 1.f : 0.f, 0.45f, dash_blur);
    const float cl = band(std::fabs(d) - lane, 0.07f, lat) * dash;
    paint = white;
    return cl;
  }
  const float dash = lerpf(fracf(a / 6.f) < 0.5f ? 1.f : 0.f, 0.5f, dash_blur);
  paint = white;
  return band(d, 0.07f, lat) * dash;
}

}  // namespace

Rgb ground_albedo(const View& v, float gx, float gy, float lat, float dep) {
  const City::Impl& c = *v.city;
  const int ix = int(std::floor(gx / kCell)), iy = int(std::floor(gy / kCell));
  const float fine = 1.f - smoothstepf(0.02f, 0.09f, lat);
  if (ix < 0 || iy < 0 || ix >= c.nx || iy >= c.ny) {
    return grass_colour(v.season) * (0.85f + 0.3f * value_noise(gx * 0.1f, gy * 0.1f, 91));
  }
  const uint32_t seed = c.sky_seed;
  switch (c.ground_at(ix, iy)) {
    case GroundKind::Road: {
      const float n = value_noise(gx * 0.22f, gy * 0.22f, seed + 1);
      Rgb a = Rgb{0.25f, 0.25f, 0.26f} * (0.88f + 0.22f * n);
      if (value_noise(gx * 0.07f + 3.f, gy * 0.07f, seed + 2) > 0.74f) a = a * 0.86f;  // patches
      if (fine > 0.f) {
        const float g =
            unit(hash2(int(std::floor(gx * 20.f)), int(std::floor(gy * 20.f)), seed + 3));
        a = a * (1.f + fine * 0.12f * (g - 0.5f));
      }
      Rgb paint;
      const float m = road_marking(c, gx, gy, ix, iy, lat, dep, paint);
      if (m > 0.f) a = mix(a, paint, m * 0.95f);
      return a;
    }
    case GroundKind::Sidewalk: {
      Rgb s =
          Rgb{0.60f, 0.59f, 0.56f} * (0.93f + 0.12f * value_noise(gx * 0.3f, gy * 0.3f, seed + 4));
      // Kerb stones along the road edge.
      const int iv = c.near_v[size_t(ix)], ih = c.near_h[size_t(iy)];
      const float dx = gx - c.vx[size_t(iv)], dy = gy - c.hy[size_t(ih)];
      const float ex = std::fabs(dx) - c.vrhw[size_t(iv)], ey = std::fabs(dy) - c.hrhw[size_t(ih)];
      const Rgb kerb = {0.74f, 0.73f, 0.70f};
      if (ex >= 0.f && ex < 0.3f) {
        const float rx = c.vx[size_t(iv)] + (dx > 0 ? 1.f : -1.f) * (c.vrhw[size_t(iv)] - 0.25f);
        if (c.ground_at(int(std::floor(rx / kCell)), iy) == GroundKind::Road)
          return ex < 0.06f ? kerb * 0.7f : kerb;
      }
      if (ey >= 0.f && ey < 0.3f) {
        const float ry = c.hy[size_t(ih)] + (dy > 0 ? 1.f : -1.f) * (c.hrhw[size_t(ih)] - 0.25f);
        if (c.ground_at(ix, int(std::floor(ry / kCell))) == GroundKind::Road)
          return ey < 0.06f ? kerb * 0.7f : kerb;
      }
      if (fine > 0.f) {
        const float sl = 1.0f;
        const float sx = gx / sl, sy = gy / sl;
        const float tone =
            0.93f + 0.12f * unit(hash2(int(std::floor(sx)), int(std::floor(sy)), seed + 5));
        const bool joint = fracf(sx) < 0.035f || fracf(sy) < 0.035f;
        s = mix(s, joint ? s * 0.78f : s * tone, fine);
      }
      return s;
    }
    case GroundKind::Park: {
      Rgb g =
          grass_colour(v.season) * (0.82f + 0.3f * value_noise(gx * 0.18f, gy * 0.18f, seed + 6));
      if (fine > 0.f) {
        const float n =
            unit(hash2(int(std::floor(gx * 12.f)), int(std::floor(gy * 12.f)), seed + 7));
        g = g * (1.f + fine * 0.2f * (n - 0.5f));
      }
      return g;
    }
    case GroundKind::Plaza: {
      const float sl = 2.0f;
      const int px = int(std::floor(gx / sl)), py = int(std::floor(gy / sl));
      Rgb s = ((px + py) & 1) ? Rgb{0.72f, 0.68f, 0.61f} : Rgb{0.60f, 0.56f, 0.52f};
      s = s * (0.95f + 0.08f * value_noise(gx * 0.2f, gy * 0.2f, seed + 8));
      const float mid = 1.f - smoothstepf(0.05f, 0.25f, lat);
      if (mid > 0.f && (fracf(gx / sl) < 0.02f || fracf(gy / sl) < 0.02f))
        s = mix(s, s * 0.75f, mid);
      return s;
    }
    case GroundKind::Courtyard:
      return Rgb{0.43f, 0.41f, 0.37f} *
             (0.85f + 0.25f * value_noise(gx * 0.4f, gy * 0.4f, seed + 9));
    case GroundKind::Floor:
      return {0.3f, 0.3f, 0.3f};
  }
  return {0.3f, 0.3f, 0.3f};
}

}  // namespace stun::synth::procgen::render_detail
