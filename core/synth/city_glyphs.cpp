// The synthetic city, part 5 of 5 (city_detail.h): the glyph atlas of the
// shop signs.

#include <cstdint>
#include <vector>

#include "core/synth/city_detail.h"

namespace stun::synth::procgen::city_detail {

// Glyphs for signs: 3-6 strokes between the nodes of a 3 x 3 lattice, so
// they look like letters of an unknown script.
void Generator::make_glyphs() {
  City::Impl& c = *c_;
  constexpr int W = City::Impl::kGlyphW, H = City::Impl::kGlyphH;
  c.glyphs.assign(size_t(City::Impl::kGlyphs) * H, 0);
  const float nx[3] = {2.f, 5.5f, 9.f}, ny[3] = {2.f, 7.5f, 13.f};
  struct Stroke {
    int a, b;
  };
  std::vector<Stroke> strokes;
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 2; ++k) strokes.push_back({r * 3 + k, r * 3 + k + 1});
  for (int k = 0; k < 3; ++k)
    for (int r = 0; r < 2; ++r) strokes.push_back({r * 3 + k, (r + 1) * 3 + k});
  for (int r = 0; r < 2; ++r)
    for (int k = 0; k < 2; ++k) {
      strokes.push_back({r * 3 + k, (r + 1) * 3 + k + 1});
      strokes.push_back({r * 3 + k + 1, (r + 1) * 3 + k});
    }
  Rng r(mix_seed(p_.seed, 0x61F9ull));
  for (int g = 0; g < City::Impl::kGlyphs; ++g) {
    const int n = r.range(3, 6);
    uint32_t used = 0;
    for (int k = 0; k < n; ++k) used |= 1u << (r.next() % strokes.size());
    for (int y = 0; y < H; ++y) {
      uint16_t row = 0;
      for (int x = 0; x < W; ++x) {
        const float px = float(x) + 0.5f, py = float(y) + 0.5f;
        for (size_t s = 0; s < strokes.size(); ++s) {
          if (!(used >> s & 1)) continue;
          const float ax = nx[strokes[s].a % 3], ay = ny[strokes[s].a / 3];
          const float bx = nx[strokes[s].b % 3], by = ny[strokes[s].b / 3];
          const float vx = bx - ax, vy = by - ay;
          const float t = clampf(((px - ax) * vx + (py - ay) * vy) / (vx * vx + vy * vy), 0.f, 1.f);
          const float dx = px - (ax + t * vx), dy = py - (ay + t * vy);
          if (dx * dx + dy * dy <= 1.25f * 1.25f) {
            row = uint16_t(row | (1u << x));
            break;
          }
        }
      }
      c.glyphs[size_t(g) * H + y] = row;
    }
  }
}

}  // namespace stun::synth::procgen::city_detail
