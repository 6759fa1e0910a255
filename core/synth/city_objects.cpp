// The synthetic city, part 4 of 5 (city_detail.h): the objects standing on the
// ground (trees, street lights, parked vehicles, statues, benches) and their
// bins for the renderer.

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "core/synth/city_detail.h"

namespace stun::synth::procgen::city_detail {
namespace {

constexpr float kPi = 3.14159265358979f;

}  // namespace

bool Generator::free_ground(float x, float y, bool sidewalk_only) const {
  const int ix = int(std::floor(x / kCell)), iy = int(std::floor(y / kCell));
  if (ix < 0 || iy < 0 || ix >= c_->nx || iy >= c_->ny) return false;
  if (c_->occ[cell(ix, iy)]) return false;
  const GroundKind k = c_->ground_at(ix, iy);
  return sidewalk_only ? k == GroundKind::Sidewalk : k != GroundKind::Floor;
}

uint32_t Generator::car_colour() {
  static const uint32_t palette[] = {0xE8E8E6, 0x1A1A1C, 0x9EA2A6, 0x5C6064, 0x1F3358, 0x8C1C1C,
                                     0x24402C, 0xC9BFA8, 0x3C4A6E, 0xD0D4D8, 0x6A2430, 0x2F2F33};
  return palette[rng_.next() % (sizeof(palette) / sizeof(palette[0]))];
}

// NOLINTNEXTLINE(bugprone-easily-swappable-parameters): a position and a size
void Generator::add_tree(float x, float y, float scale) {  // scale: park trees grow larger
  Sprite s{};
  s.x = x;
  s.y = y;
  s.h = float(rng_.uniform(6.0, 10.5)) * scale;
  s.w = s.h * float(rng_.uniform(0.38, 0.56));
  s.heading = 0;
  s.seed = uint32_t(rng_.next());
  s.colour = 0;
  s.kind = SpriteKind::Tree;
  c_->sprites.push_back(s);
}

// Along one side of a street run: trees, street lights, parked vehicles.
// `centre` is the street's centre line, `side` the kerb (-1, +1), [a0, a1] the run along it.
// NOLINTNEXTLINE(bugprone-easily-swappable-parameters): a street and its extent
void Generator::street_side(bool vertical, float centre, float rhw, float a0, float a1, int side) {
  auto put = [&](float along, float off) {
    return vertical ? std::pair<float, float>{centre + side * off, along}
                    : std::pair<float, float>{along, centre + side * off};
  };
  if (rng_.chance(0.38)) {
    const float spacing = float(rng_.uniform(8.5, 14.0));
    for (float a = a0 + float(rng_.uniform(1.0, 5.0)); a < a1 - 1.f; a += spacing) {
      const auto [x, y] = put(a + float(rng_.uniform(-0.4, 0.4)), rhw + 1.0f);
      if (free_ground(x, y, true)) add_tree(x, y, 1.f);
    }
  }
  {
    const float spacing = float(rng_.uniform(24.0, 32.0));
    for (float a = a0 + (side > 0 ? 0.5f * spacing : 3.f); a < a1 - 1.f; a += spacing) {
      const auto [x, y] = put(a, rhw + 0.35f);
      if (!free_ground(x, y, true)) continue;
      Sprite s{};
      s.x = x;
      s.y = y;
      s.h = float(rng_.uniform(6.5, 8.0));
      s.w = 3.4f;
      // The arm points from the kerb towards the road centre.
      s.heading = vertical ? (side > 0 ? kPi : 0.f) : (side > 0 ? -0.5f * kPi : 0.5f * kPi);
      s.seed = uint32_t(rng_.next());
      s.colour = 0x3A3C3E;
      s.kind = SpriteKind::StreetLight;
      c_->sprites.push_back(s);
    }
  }
  const double occupancy = rng_.uniform(0.15, 0.8);
  for (float a = a0 + 4.f + float(rng_.uniform(0.0, 2.0)); a < a1 - 7.f;
       a += float(rng_.uniform(5.6, 7.0))) {
    if (!rng_.chance(occupancy)) continue;
    const bool van = rng_.chance(0.15);
    const auto [x, y] = put(a + 2.5f, rhw - 1.05f);
    Sprite s{};
    s.x = x;
    s.y = y;
    s.w = van ? float(rng_.uniform(4.9, 5.5)) : float(rng_.uniform(4.1, 4.8));  // length
    s.h = van ? float(rng_.uniform(2.0, 2.4)) : float(rng_.uniform(1.4, 1.55));
    // Right-hand traffic: parked facing the direction of their lane.
    s.heading = vertical ? (side > 0 ? 0.5f * kPi : -0.5f * kPi) : (side > 0 ? kPi : 0.f);
    s.seed = uint32_t(rng_.next());
    s.colour = van && rng_.chance(0.5) ? 0xE6E6E2 : car_colour();
    s.kind = van ? SpriteKind::ParkedVan : SpriteKind::ParkedCar;
    c_->sprites.push_back(s);
  }
}

void Generator::place_street_objects() {
  const int by = nh_ - 1, bx = nv_ - 1;
  for (int i = 0; i < nv_; ++i) {
    for (int j = 0; j < by; ++j) {
      if (!c_->vseg[size_t(i) * by + j]) continue;
      const float a0 = c_->hy[j] + c_->hhw[j] + 1.f, a1 = c_->hy[j + 1] - c_->hhw[j + 1] - 1.f;
      for (int side : {-1, 1}) street_side(true, c_->vx[i], c_->vrhw[i], a0, a1, side);
    }
  }
  for (int j = 0; j < nh_; ++j) {
    for (int i = 0; i < bx; ++i) {
      if (!c_->hseg[size_t(j) * bx + i]) continue;
      const float a0 = c_->vx[i] + c_->vhw[i] + 1.f, a1 = c_->vx[i + 1] - c_->vhw[i + 1] - 1.f;
      for (int side : {-1, 1}) street_side(false, c_->hy[j], c_->hrhw[j], a0, a1, side);
    }
  }
}

void Generator::place_block_objects() {
  for (const Block& b : blocks_) {
    if (b.kind == BlockKind::Park) {
      const float step = 8.f;
      for (float y = b.y0 + 3.f; y < b.y1 - 3.f; y += step) {
        for (float x = b.x0 + 3.f; x < b.x1 - 3.f; x += step) {
          if (!rng_.chance(0.6)) continue;
          const float tx = x + float(rng_.uniform(0.0, step - 2.0));
          const float ty = y + float(rng_.uniform(0.0, step - 2.0));
          if (tx < b.x1 - 2.f && ty < b.y1 - 2.f) add_tree(tx, ty, float(rng_.uniform(1.0, 1.4)));
        }
      }
    } else if (b.kind == BlockKind::Plaza) {
      for (float x = b.x0 + 4.f; x < b.x1 - 3.f; x += 9.f) {
        if (rng_.chance(0.7)) add_tree(x, b.y0 + 3.5f, 1.f);
        if (rng_.chance(0.7)) add_tree(x, b.y1 - 3.5f, 1.f);
      }
      if (rng_.chance(0.75)) {
        Sprite s{};
        s.x = 0.5f * (b.x0 + b.x1);
        s.y = 0.5f * (b.y0 + b.y1);
        s.w = float(rng_.uniform(2.2, 3.2));
        s.h = float(rng_.uniform(5.0, 8.0));
        s.heading = 0;
        s.seed = uint32_t(rng_.next());
        s.colour = rng_.chance(0.5) ? 0x3B4A3A : 0x4A3A2A;
        s.kind = SpriteKind::Statue;
        c_->sprites.push_back(s);
      }
      for (int k = 0; k < 4; ++k) {
        Sprite s{};
        s.x = b.x0 + float(rng_.uniform(5.0, std::max(5.5, double(b.x1 - b.x0) - 5.0)));
        s.y = b.y0 + float(rng_.uniform(6.0, std::max(6.5, double(b.y1 - b.y0) - 6.0)));
        s.w = 1.8f;
        s.h = 0.85f;
        s.heading = 0;
        s.seed = uint32_t(rng_.next());
        s.colour = 0x5A3A22;
        s.kind = SpriteKind::Bench;
        c_->sprites.push_back(s);
      }
    }
  }
}

void Generator::bin_sprites() {
  City::Impl& c = *c_;
  c.bnx = std::max(1, int(std::ceil(p_.width_m / c.bin_size)));
  c.bny = std::max(1, int(std::ceil(p_.height_m / c.bin_size)));
  const size_t nb = size_t(c.bnx) * c.bny;
  c.bin_start.assign(nb + 1, 0);
  auto bin_of = [&](const Sprite& s) {
    const int bx = std::clamp(int(s.x / c.bin_size), 0, c.bnx - 1);
    const int by = std::clamp(int(s.y / c.bin_size), 0, c.bny - 1);
    return size_t(by) * c.bnx + bx;
  };
  for (const Sprite& s : c.sprites) ++c.bin_start[bin_of(s) + 1];
  for (size_t b = 0; b < nb; ++b) c.bin_start[b + 1] += c.bin_start[b];
  c.bin_items.assign(c.sprites.size(), 0);
  std::vector<uint32_t> fill(c.bin_start.begin(), c.bin_start.end() - 1);
  for (size_t k = 0; k < c.sprites.size(); ++k)
    c.bin_items[fill[bin_of(c.sprites[k])]++] = uint32_t(k);
}

}  // namespace stun::synth::procgen::city_detail
