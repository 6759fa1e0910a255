// Rendering, part 1 of 4 (render_detail.h): render_view, a view column by
// column (the cast against the walls, their facades, the ground, the sky),
// then its sprites.

#include "core/synth/render.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "core/synth/city_impl.h"
#include "core/synth/facade.h"
#include "core/synth/render_detail.h"
#include "core/util/error.h"

namespace stun::synth {
using namespace procgen;
using namespace procgen::render_detail;
namespace {

constexpr float kMaxDepth = 250.f;  // walls further away are not cast
constexpr int kMaxHits = 24;        // walls per column (skyline layers)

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

// ---------------------------------------------------------------- render_view's phases

// Throws StunError unless the camera's image size, pose and field of view are usable.
void check_camera(const Camera& cam) {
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
}

// Fills the per-row tables (each sized H): slope of the ray (tan of elevation
// at unit forward depth), ground depth, ground fog.
// NOLINTNEXTLINE(bugprone-easily-swappable-parameters): three outputs, one call
void row_tables(const View& v, std::vector<float>& slope, std::vector<float>& gdepth,
                std::vector<float>& gfog) {
  const int H = v.H;
  for (int r = 0; r < H; ++r) {
    slope[size_t(r)] = (v.horizon - (float(r) + 0.5f)) / v.f;
    const float s = slope[size_t(r)];
    const float D = s < -1e-6f ? std::min(v.camz / -s, 5000.f) : 5000.f;
    gdepth[size_t(r)] = D;
    gfog[size_t(r)] = 1.f - std::exp(-v.fog_k * D);
  }
}

// The first image row whose centre is at or below image row y, clamped to [0, H].
inline int row_of(float y, int H) { return std::clamp(int(std::ceil(y - 0.5f)), 0, H); }

// Cast of one column's ray (dx, dy): the walls entered along it, nearest
// first, each visible above the ones in front of it; returns their number.
int cast_column(const City::Impl& c, const View& v, const Camera& cam, double dx, double dy,
                uint32_t cam_cell, Hit (&hits)[kMaxHits]) {
  const int H = v.H;
  int nh = 0;
  float cover = float(H) + 1e6f;
  uint32_t cur = cam_cell;
  walk_grid(c, cam.x, cam.y, dx, dy, kMaxDepth, [&](int ix, int iy, double t, int axis, int step) {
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
  return nh;
}

// One image column: its index and its ray at unit forward depth.
struct ColumnRay {
  int col;
  double dx, dy;
  float dlen;  // length of (dx, dy)
};

// Walls of one column: shades, nearest first, the rows each hit shows above
// the ones in front of it, below row `limit`; returns the top row reached.
int shade_walls(const City::Impl& c, const View& v, const ColumnRay& ray, const Hit* hits, int nh,
                int limit, const std::vector<float>& slope, FacadeColumn& fcol, RenderOutput& out,
                std::vector<float>& depth) {
  const int W = v.W, H = v.H;
  const int col = ray.col;
  const double dx = ray.dx, dy = ray.dy;
  const float dlen = ray.dlen;
  for (int i = 0; i < nh; ++i) {
    const Hit& h = hits[i];
    const int r0 = row_of(h.top, H);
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
  return limit;
}

}  // namespace

RenderOutput render_view(const City& city, const Camera& cam, const Conditions& cond,
                         const std::vector<Transient>& transients) {
  check_camera(cam);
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
  row_tables(v, slope, gdepth, gfog);
  const uint32_t cam_cell = c.occ_at_m(float(cam.x), float(cam.y));
  Sky sky;
  sky.init(v, slope);

  FacadeColumn fcol;

  for (int col = 0; col < W; ++col) {
    const double k = (double(col) + 0.5 - 0.5 * W) / v.f;
    const double dx = v.fx + v.rx * k, dy = v.fy + v.ry * k;
    const float dlen = float(std::sqrt(dx * dx + dy * dy));
    // Cast: walls entered along the ray, nearest first, each visible above
    // the ones in front of it.
    Hit hits[kMaxHits];
    const int nh = cast_column(c, v, cam, dx, dy, cam_cell, hits);

    // Ground below the first wall (or the horizon).
    const float ground_line =
        nh > 0 ? std::max(v.horizon + v.f * v.camz / hits[0].t, v.horizon) : v.horizon;
    const int g0 = row_of(ground_line, H);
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
    const int limit =
        shade_walls(c, v, ColumnRay{col, dx, dy, dlen}, hits, nh, g0, slope, fcol, out, depth);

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
