#include "core/synth/render.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "core/synth/city_impl.h"
#include "core/synth/facade.h"
#include "core/synth/sprites.h"
#include "core/util/error.h"

namespace stun::synth {
using namespace procgen;
namespace {

constexpr float kMaxDepth = 250.f;     // walls further away are not cast
constexpr float kSpriteRange = 160.f;  // objects further away are not drawn
constexpr int kMaxHits = 24;           // walls per column (skyline layers)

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

inline uint8_t to_u8(float v) { return v <= 0.f ? 0 : v >= 1.f ? 255 : uint8_t(v * 255.f + 0.5f); }

inline float fracf(float x) { return x - std::floor(x); }

// Box-filtered coverage of a band |d| < half seen with pixel footprint px.
inline float band(float d, float half, float px) {
  px = std::max(px, 1e-3f);
  return clampf((half + 0.5f * px - std::fabs(d)) / px, 0.f, 1.f);
}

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

// ---------------------------------------------------------------- ground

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

// ---------------------------------------------------------------- sky

// The sky of one view: gradient and sun glow are separable into per-row and
// per-column factors; clouds are smooth, so they are evaluated on a lattice
// every 4 pixels and interpolated.
struct Sky {
  static constexpr int kStep = 4;
  std::vector<float> t_row, glow_row, glow_col;
  int gx = 0, gy = 0;
  std::vector<float> cover, shade;  // cloud lattice
  Rgb cloud_lit;

  void init(const View& v, const std::vector<float>& slope) {
    const int W = v.W, H = v.H;
    t_row.resize(size_t(H));
    glow_row.resize(size_t(H));
    for (int r = 0; r < H; ++r) {
      const float e = std::max(slope[size_t(r)], 0.f);
      t_row[size_t(r)] = std::pow(clampf(e / 0.9f, 0.f, 1.f), 0.55f);
      glow_row[size_t(r)] = std::exp(-std::fabs(std::atan(e) - v.sun_el) * 2.5f);
    }
    glow_col.resize(size_t(W));
    for (int c = 0; c < W; ++c) {
      const double k = (double(c) + 0.5 - 0.5 * W) / v.f;
      const float az = std::atan2(float(v.fy + v.ry * k), float(v.fx + v.rx * k));
      glow_col[size_t(c)] = std::pow(std::max(0.f, std::cos(az - v.sun_az)), 6.f);
    }
    cloud_lit = mix(v.horizon_sky, Rgb{1, 1, 1} * luma(v.horizon_sky) * 1.25f, 0.6f);
    const int sky_rows = std::clamp(int(std::ceil(v.horizon - 0.5f)), 0, H);
    if (v.clouds <= 0.f || sky_rows == 0) return;
    gx = (W - 1) / kStep + 2;
    gy = (sky_rows - 1) / kStep + 2;
    cover.assign(size_t(gx) * gy, 0.f);
    shade.assign(size_t(gx) * gy, 1.f);
    for (int j = 0; j < gy; ++j) {
      const float row_c = float(j * kStep) + 0.5f;
      const float s = (v.horizon - row_c) / v.f;
      for (int i = 0; i < gx; ++i) {
        const double k = (double(i * kStep) + 0.5 - 0.5 * W) / v.f;
        const double dx = v.fx + v.rx * k, dy = v.fy + v.ry * k;
        const double dl = std::sqrt(dx * dx + dy * dy);
        const float e = float(s / dl);
        if (e <= 0.01f) continue;
        const float dist = std::min(1500.f / e, 40000.f);
        const float qx = float(v.cx + dx / dl * dist) / 1100.f,
                    qy = float(v.cy + dy / dl * dist) / 1100.f;
        const float n = fbm3(qx, qy, v.sky_seed);
        const size_t q = size_t(j) * gx + i;
        cover[q] =
            smoothstepf(1.f - v.clouds, 1.f - v.clouds + 0.28f, n) * smoothstepf(0.01f, 0.09f, e);
        if (cover[q] > 0.f)
          shade[q] = 0.78f + 0.3f * value_noise(qx * 4.f, qy * 4.f, v.sky_seed + 1);
      }
    }
  }

  Rgb at(const View& v, int r, int c) const {
    const float g = glow_col[size_t(c)] * glow_row[size_t(r)];
    Rgb col = mix(v.horizon_sky, v.zenith, t_row[size_t(r)]) + v.glow * g;
    if (gx == 0) return col;
    const int i = c / kStep, j = r / kStep;
    if (j + 1 >= gy) return col;
    const float fx = float(c - i * kStep) / kStep, fy = float(r - j * kStep) / kStep;
    const size_t q = size_t(j) * gx + i;
    const float c00 = cover[q], c10 = cover[q + 1], c01 = cover[q + gx], c11 = cover[q + gx + 1];
    const float cv = lerpf(lerpf(c00, c10, fx), lerpf(c01, c11, fx), fy);
    if (cv <= 0.f) return col;
    const float sh =
        lerpf(lerpf(shade[q], shade[q + 1], fx), lerpf(shade[q + gx], shade[q + gx + 1], fx), fy);
    return mix(col, (cloud_lit + v.glow * (0.5f * g)) * sh, cv * 0.92f);
  }
};

// ---------------------------------------------------------------- walls

struct Hit {
  float t;    // forward depth
  float top;  // image row of the wall top
  float hx, hy;
  float u, L;   // position along the face, face length
  float top_z;  // height of the face top at u (roof line)
  uint32_t b;
  int8_t nx, ny;
};

struct WallFace {
  const Building* b;
  const Facade* facade;
  FaceKind kind;
  float u, L;
  Rgb lit, shade;  // light on the wall in the sun and in shadow
  float shadow_z;  // the wall is in shadow below this height
  float fog;
};

WallFace face_of(const View& v, const Hit& h) {
  const City::Impl& c = *v.city;
  WallFace w;
  const Building& b = c.buildings[h.b];
  w.b = &b;
  const bool front = h.nx == b.fnx && h.ny == b.fny;
  const bool second = (b.f2nx != 0 || b.f2ny != 0) && h.nx == b.f2nx && h.ny == b.f2ny;
  if (front) {
    w.facade = &b.facade;
    w.kind = FaceKind::Front;
  } else if (second) {
    w.facade = b.side_mural ? &b.side : &b.facade;
    w.kind = b.side_mural ? FaceKind::Side : FaceKind::Front;
  } else {
    w.facade = &b.side;
    w.kind = FaceKind::Side;
  }
  w.u = h.u;
  w.L = h.L;
  const float facing = float(h.nx) * v.sun_sx + float(h.ny) * v.sun_sy;
  const float lambert = v.sun_up ? v.cos_el * std::max(0.f, facing) : 0.f;
  w.shade = v.ambient * 0.92f;
  w.lit = w.shade + v.sun * lambert;
  if (lambert <= 0.f) {
    w.shadow_z = 1e9f;
  } else if (!v.shadows) {
    w.shadow_z = -1e9f;
  } else {
    w.shadow_z = shadow_top(v, h.hx + 0.25f * h.nx, h.hy + 0.25f * h.ny);
  }
  w.fog = 1.f - std::exp(-v.fog_k * h.t);
  return w;
}

inline void put(uint8_t* px, Rgb c) {
  px[0] = to_u8(c.b);
  px[1] = to_u8(c.g);
  px[2] = to_u8(c.r);
}

// ---------------------------------------------------------------- sprites

struct Draw {
  float D;    // forward depth
  float sx;   // screen column of the centre line
  float hwp;  // half width, pixels
  SpriteView view;
  PixelLabel label;
  Rgb lit;  // light on it
  float fog;
};

void add_draw(const View& v, std::vector<Draw>& out, float x, float y, float app_w, SpriteView sv,
              PixelLabel label) {
  const double rx = x - v.cx, ry = y - v.cy;
  const float D = float(rx * v.fx + ry * v.fy);
  if (D < 0.3f) return;
  const float lat = float(rx * v.rx + ry * v.ry);
  const float sx = 0.5f * float(v.W) + v.f * lat / D;
  const float hwp = v.f * 0.5f * app_w / D;
  if (sx + hwp < 0.f || sx - hwp > float(v.W)) return;
  Draw d;
  d.D = D;
  d.sx = sx;
  d.hwp = hwp;
  sv.w = app_w;
  d.view = sv;
  d.label = label;
  bool lit = v.sun_up;
  if (lit && v.shadows) lit = shadow_top(v, x, y) < 0.6f * sv.h;
  const float lambert = 0.45f * v.cos_el + 0.35f * v.sin_el;
  d.lit = v.ambient + (lit ? v.sun * lambert : Rgb{0, 0, 0});
  d.fog = 1.f - std::exp(-v.fog_k * D);
  out.push_back(d);
}

// Orientation of a vehicle relative to the view: side factor, back or front.
void vehicle_view(const View& v, float x, float y, float heading, float length, float width,
                  SpriteView& sv, float& app_w) {
  double vx = x - v.cx, vy = y - v.cy;
  const double n = std::max(1e-6, std::sqrt(vx * vx + vy * vy));
  vx /= n;
  vy /= n;
  const float hx = std::cos(heading), hy = std::sin(heading);
  const float along = float(hx * vx + hy * vy);
  const float side = std::fabs(float(hx * vy - hy * vx));
  sv.side = side;
  sv.away = along > 0.f;
  // Screen right at the object, perpendicular to the view ray.
  const float rx = float(vy), ry = float(-vx);
  sv.front_sign = (hx * rx + hy * ry) >= 0.f ? 1.f : -1.f;
  app_w = length * side + width * std::fabs(along);
}

void gather_sprites(const View& v, const std::vector<Transient>& transients,
                    std::vector<Draw>& out) {
  const City::Impl& c = *v.city;
  const float tan_half = 0.5f * float(v.W) / v.f;
  // Bounding box of the view triangle.
  const double R = kSpriteRange;
  double xs[3] = {v.cx, v.cx + R * (v.fx - v.rx * tan_half), v.cx + R * (v.fx + v.rx * tan_half)};
  double ys[3] = {v.cy, v.cy + R * (v.fy - v.ry * tan_half), v.cy + R * (v.fy + v.ry * tan_half)};
  const double x0 = std::min({xs[0], xs[1], xs[2]}) - 8, x1 = std::max({xs[0], xs[1], xs[2]}) + 8;
  const double y0 = std::min({ys[0], ys[1], ys[2]}) - 8, y1 = std::max({ys[0], ys[1], ys[2]}) + 8;
  const int bx0 = std::max(0, int(x0 / c.bin_size)),
            bx1 = std::min(c.bnx - 1, int(x1 / c.bin_size));
  const int by0 = std::max(0, int(y0 / c.bin_size)),
            by1 = std::min(c.bny - 1, int(y1 / c.bin_size));
  for (int by = by0; by <= by1; ++by) {
    for (int bx = bx0; bx <= bx1; ++bx) {
      const size_t b = size_t(by) * c.bnx + bx;
      for (uint32_t k = c.bin_start[b]; k < c.bin_start[b + 1]; ++k) {
        const Sprite& s = c.sprites[c.bin_items[k]];
        const double rx = s.x - v.cx, ry = s.y - v.cy;
        const double D = rx * v.fx + ry * v.fy;
        if (D < 0.3 || D > R) continue;
        SpriteView sv{};
        sv.h = s.h;
        sv.seed = s.seed;
        sv.season = v.season;
        sv.colour = rgb_hex(s.colour);
        float app_w = s.w;
        switch (s.kind) {
          case SpriteKind::Tree:
            sv.shape = Shape::Tree;
            break;
          case SpriteKind::StreetLight: {
            sv.shape = Shape::StreetLight;
            const float arm_x = std::cos(s.heading), arm_y = std::sin(s.heading);
            double vx = rx, vy = ry;
            const double n = std::max(1e-6, std::sqrt(vx * vx + vy * vy));
            vx /= n;
            vy /= n;
            sv.arm = 1.6f * float(arm_x * vy - arm_y * vx);
            app_w = 2.f * (std::fabs(sv.arm) + 0.4f);
            break;
          }
          case SpriteKind::ParkedCar:
          case SpriteKind::ParkedVan:
            sv.shape = s.kind == SpriteKind::ParkedCar ? Shape::Car : Shape::Van;
            vehicle_view(v, s.x, s.y, s.heading, s.w, s.kind == SpriteKind::ParkedCar ? 1.8f : 2.0f,
                         sv, app_w);
            break;
          case SpriteKind::Statue:
            sv.shape = Shape::Statue;
            break;
          case SpriteKind::Bench:
            sv.shape = Shape::Bench;
            break;
        }
        add_draw(v, out, s.x, s.y, app_w, sv, PixelLabel::StaticObject);
      }
    }
  }
  for (const Transient& t : transients) {
    SpriteView sv{};
    sv.h = float(t.height);
    sv.seed = hash32(uint32_t(int32_t(std::floor(t.x * 10))) ^
                     hash32(uint32_t(int32_t(std::floor(t.y * 10)))));
    sv.season = v.season;
    sv.colour = rgb_hex(t.colour);
    switch (t.kind) {
      case Transient::Kind::Car:
        sv.shape = Shape::Car;
        break;
      case Transient::Kind::Van:
        sv.shape = Shape::Van;
        break;
      case Transient::Kind::Bus:
        sv.shape = Shape::Bus;
        break;
      case Transient::Kind::Pedestrian:
        sv.shape = Shape::Pedestrian;
        break;
    }
    float app_w = float(t.width);
    if (t.kind != Transient::Kind::Pedestrian) {
      float unused;
      vehicle_view(v, float(t.x), float(t.y), float(t.heading), 4.5f, 1.8f, sv, unused);
    }
    add_draw(v, out, float(t.x), float(t.y), std::max(0.05f, app_w), sv, PixelLabel::Transient);
  }
}

void draw_sprites(const View& v, std::vector<Draw>& draws, std::vector<float>& depth,
                  cv::Mat& image, cv::Mat& labels) {
  std::sort(draws.begin(), draws.end(), [](const Draw& a, const Draw& b) {
    if (a.D != b.D) return a.D > b.D;
    return a.sx < b.sx;
  });
  const int W = v.W, H = v.H;
  for (const Draw& d : draws) {
    const int c0 = std::max(0, int(std::floor(d.sx - d.hwp)));
    const int c1 = std::min(W - 1, int(std::ceil(d.sx + d.hwp)));
    const float row_bottom = v.horizon + v.f * v.camz / d.D;
    const float row_top = v.horizon - v.f * (d.view.h - v.camz) / d.D;
    const int r0 = std::max(0, int(std::floor(row_top)));
    const int r1 = std::min(H - 1, int(std::ceil(row_bottom)));
    if (c0 > c1 || r0 > r1) continue;
    const float m_per_px = d.D / v.f;
    const float left = d.sx - d.hwp;
    for (int r = r0; r <= r1; ++r) {
      const float zm = v.camz + (v.horizon - (float(r) + 0.5f)) * m_per_px;
      if (zm < 0.f || zm > d.view.h) continue;
      uint8_t* img = image.ptr<uint8_t>(r);
      uint8_t* lab = labels.ptr<uint8_t>(r);
      float* dep = depth.data() + size_t(r) * W;
      for (int c = c0; c <= c1; ++c) {
        if (dep[c] <= d.D) continue;
        const float xm = (float(c) + 0.5f - left) * m_per_px - 0.5f * d.view.w;
        if (std::fabs(xm) > 0.5f * d.view.w) continue;
        SpriteShade s;
        if (!shade_sprite(d.view, xm, zm, m_per_px, s)) continue;
        Rgb col = s.albedo * d.lit + s.emit * v.night;
        col = mix(col, v.fog, d.fog);
        put(img + 3 * c, col);
        lab[c] = uint8_t(d.label);
        dep[c] = d.D;
      }
    }
  }
}

}  // namespace

RenderOutput render_view(const City& city, const Camera& cam, const Conditions& cond,
                         const std::vector<Transient>& transients) {
  if (cam.width <= 0 || cam.height <= 0 || cam.width > 16384 || cam.height > 16384) {
    throw StunError("render: image size " + std::to_string(cam.width) + " x " +
                    std::to_string(cam.height) + " is not valid");
  }
  for (double v : {cam.x, cam.y, cam.z, cam.heading, cam.pitch})
    if (!std::isfinite(v)) throw StunError("render: the camera pose is not finite");
  if (!(cam.z > 0.0) || !(std::fabs(cam.pitch) < 1.4))
    throw StunError("render: camera height must be > 0 and |pitch| < 1.4 rad");
  if (!(cam.hfov > 0.05 && cam.hfov < 3.0)) {
    throw StunError("render: horizontal field of view " + std::to_string(cam.hfov) +
                    " rad is outside 0.05 .. 3");
  }
  const City::Impl& c = city.impl();
  const View v = make_view(c, cam, cond);
  const int W = v.W, H = v.H;
  RenderOutput out;
  out.image.create(H, W, CV_8UC3);
  out.labels.create(H, W, CV_8UC1);
  // Reused per thread: large fresh buffers cost page faults on every image.
  thread_local std::vector<float> depth;
  depth.assign(size_t(W) * H, std::numeric_limits<float>::infinity());

  // Per row: slope of the ray (tan of elevation at unit forward depth),
  // ground depth, ground fog, ground pixel footprints.
  std::vector<float> slope(static_cast<size_t>(H)), gdepth(static_cast<size_t>(H)),
      gfog(static_cast<size_t>(H));
  for (int r = 0; r < H; ++r) {
    slope[size_t(r)] = (v.horizon - (float(r) + 0.5f)) / v.f;
    const float s = slope[size_t(r)];
    const float D = s < -1e-6f ? std::min(v.camz / -s, 5000.f) : 5000.f;
    gdepth[size_t(r)] = D;
    gfog[size_t(r)] = 1.f - std::exp(-v.fog_k * D);
  }
  const uint32_t cam_cell = c.occ_at_m(float(cam.x), float(cam.y));
  Sky sky;
  sky.init(v, slope);

  FacadeColumn fcol;
  auto row_of = [&](float y) { return std::clamp(int(std::ceil(y - 0.5f)), 0, H); };

  for (int col = 0; col < W; ++col) {
    const double k = (double(col) + 0.5 - 0.5 * W) / v.f;
    const double dx = v.fx + v.rx * k, dy = v.fy + v.ry * k;
    const float dlen = float(std::sqrt(dx * dx + dy * dy));
    // Cast: walls entered along the ray, nearest first, each visible above
    // the ones in front of it.
    Hit hits[kMaxHits];
    int nh = 0;
    float cover = float(H) + 1e6f;
    uint32_t cur = cam_cell;
    walk_grid(c, cam.x, cam.y, dx, dy, kMaxDepth,
              [&](int ix, int iy, double t, int axis, int step) {
                const uint32_t o = c.occ[size_t(iy) * c.nx + ix];
                if (o == cur) return true;
                cur = o;
                if (!o) return true;
                const float tf = std::max(float(t), 0.05f);
                const Building& b = c.buildings[o - 1];
                const int nx = axis == 0 ? -step : 0, ny = axis == 1 ? -step : 0;
                const float hx = float(cam.x + t * dx), hy = float(cam.y + t * dy);
                float L;
                const float u = face_u(b, nx, ny, hx, hy, L);
                const float top_z = face_top(b, nx == b.fnx && ny == b.fny, u, L);
                const float top = v.horizon - v.f * (top_z - v.camz) / tf;
                if (top >= cover) return true;
                Hit& h = hits[nh++];
                h.t = tf;
                h.top = top;
                h.hx = hx;
                h.hy = hy;
                h.u = u;
                h.L = L;
                h.top_z = top_z;
                h.b = o - 1;
                h.nx = int8_t(nx);
                h.ny = int8_t(ny);
                cover = top;
                return top > 0.f && nh < kMaxHits;
              });

    // Ground below the first wall (or the horizon).
    const float ground_line =
        nh > 0 ? std::max(v.horizon + v.f * v.camz / hits[0].t, v.horizon) : v.horizon;
    const int g0 = row_of(ground_line);
    auto ground_pixel = [&](int r) {
      const float D = gdepth[size_t(r)];
      const float gx = float(cam.x + D * dx), gy = float(cam.y + D * dy);
      const float lat = D * dlen / v.f;
      const float dep = D * D / (v.f * std::max(v.camz, 0.3f));
      const Rgb a = ground_albedo(v, gx, gy, lat, dep);
      bool lit = v.sun_up;
      if (lit && v.shadows) lit = shadow_top(v, gx, gy) <= 0.f;
      Rgb colr = a * (v.ambient + (lit ? v.sun * v.sin_el : Rgb{0, 0, 0}));
      colr = mix(colr, v.fog, gfog[size_t(r)]);
      put(out.image.ptr<uint8_t>(r) + 3 * col, colr);
      out.labels.ptr<uint8_t>(r)[col] = uint8_t(PixelLabel::Ground);
      depth[size_t(r) * W + col] = D;
    };
    for (int r = g0; r < H; ++r) ground_pixel(r);

    // Walls.
    int limit = g0;
    for (int i = 0; i < nh; ++i) {
      const Hit& h = hits[i];
      const int r0 = row_of(h.top);
      if (r0 >= limit) continue;
      const WallFace w = face_of(v, h);
      const float px = h.t * dlen / v.f;
      const float height = w.b->height, top_z = h.top_z;
      const float cosn = std::fabs(float(dx) * h.nx + float(dy) * h.ny) / dlen;
      facade_column(c, *w.facade, w.kind, height, w.u, w.L, px, px / std::max(cosn, 0.08f), fcol);
      for (int r = r0; r < limit; ++r) {
        const float z = clampf(v.camz + slope[size_t(r)] * h.t, 0.f, top_z);
        FacadeShade s;
        if (z > height) {  // gable or rooftop structure above the facade
          s.albedo = w.b->roof_colour * (w.b->roof == 1 && top_z - z < 0.25f ? 0.7f : 1.f);
          s.emit = {0, 0, 0};
          s.label = PixelLabel::PlainWall;
        } else {
          s = shade_facade(c, fcol, z);
        }
        Rgb colr = s.albedo * (z >= w.shadow_z ? w.lit : w.shade) + s.emit * v.night;
        colr = mix(colr, v.fog, w.fog);
        put(out.image.ptr<uint8_t>(r) + 3 * col, colr);
        out.labels.ptr<uint8_t>(r)[col] = uint8_t(s.label);
        depth[size_t(r) * W + col] = h.t;
      }
      limit = r0;
    }

    // Sky above everything (far ground if the camera looks over low walls).
    for (int r = 0; r < limit; ++r) {
      if (slope[size_t(r)] < 0.f) {
        ground_pixel(r);
        continue;
      }
      const Rgb s = sky.at(v, r, col);
      put(out.image.ptr<uint8_t>(r) + 3 * col, s);
      out.labels.ptr<uint8_t>(r)[col] = uint8_t(PixelLabel::Sky);
    }
  }

  std::vector<Draw> draws;
  draws.reserve(256);
  gather_sprites(v, transients, draws);
  draw_sprites(v, draws, depth, out.image, out.labels);
  return out;
}

}  // namespace stun::synth
