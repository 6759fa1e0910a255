// Rendering, part 4 of 4 (render_detail.h): the billboard objects, the city's
// sprites and the transients in view, gathered and drawn far to near.

#include <algorithm>
#include <cmath>

#include "core/synth/render_detail.h"

namespace stun::synth::procgen::render_detail {
namespace {

constexpr float kSpriteRange = 160.f;  // objects further away are not drawn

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
// NOLINTNEXTLINE(bugprone-easily-swappable-parameters): a pose and a size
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

}  // namespace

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

}  // namespace stun::synth::procgen::render_detail
