// Facades, part 1 of 3 (facade_detail.h): choosing a building's facade style.

#include "core/synth/facade.h"

#include <algorithm>
#include <cmath>

#include "core/synth/facade_detail.h"

namespace stun::synth::procgen {
using namespace facade_detail;
namespace {

Rgb jitter(Rng& r, Rgb c, float amount) {
  const float k = 1.f + float(r.uniform(-amount, amount));
  return {clampf(c.r * k * (1.f + float(r.uniform(-0.03, 0.03))), 0.f, 1.f),
          clampf(c.g * k * (1.f + float(r.uniform(-0.03, 0.03))), 0.f, 1.f),
          clampf(c.b * k * (1.f + float(r.uniform(-0.03, 0.03))), 0.f, 1.f)};
}

template <size_t N>
Rgb pick(Rng& r, const Rgb (&palette)[N]) {
  return palette[r.next() % N];
}

const Rgb kBrick[] = {{0.55f, 0.26f, 0.18f}, {0.47f, 0.22f, 0.16f}, {0.62f, 0.36f, 0.25f},
                      {0.40f, 0.20f, 0.15f}, {0.70f, 0.56f, 0.40f}, {0.36f, 0.23f, 0.19f},
                      {0.58f, 0.30f, 0.22f}};
const Rgb kStone[] = {{0.78f, 0.74f, 0.66f},
                      {0.66f, 0.64f, 0.60f},
                      {0.82f, 0.78f, 0.68f},
                      {0.58f, 0.55f, 0.50f},
                      {0.72f, 0.62f, 0.50f}};
const Rgb kRender[] = {{0.88f, 0.82f, 0.66f}, {0.80f, 0.70f, 0.58f}, {0.90f, 0.78f, 0.72f},
                       {0.70f, 0.78f, 0.78f}, {0.90f, 0.88f, 0.82f}, {0.82f, 0.60f, 0.45f},
                       {0.68f, 0.72f, 0.60f}, {0.86f, 0.84f, 0.70f}, {0.62f, 0.68f, 0.78f},
                       {0.78f, 0.52f, 0.50f}};
const Rgb kConcrete[] = {
    {0.62f, 0.62f, 0.60f}, {0.52f, 0.52f, 0.50f}, {0.70f, 0.68f, 0.64f}, {0.58f, 0.56f, 0.52f}};
const Rgb kSiding[] = {{0.78f, 0.82f, 0.86f}, {0.64f, 0.72f, 0.60f}, {0.85f, 0.80f, 0.66f},
                       {0.55f, 0.60f, 0.70f}, {0.75f, 0.55f, 0.45f}, {0.90f, 0.90f, 0.88f},
                       {0.60f, 0.50f, 0.42f}};
const Rgb kCurtain[] = {{0.22f, 0.33f, 0.40f},
                        {0.20f, 0.30f, 0.30f},
                        {0.30f, 0.32f, 0.38f},
                        {0.34f, 0.42f, 0.50f},
                        {0.28f, 0.36f, 0.34f}};
const Rgb kFrame[] = {{0.92f, 0.91f, 0.88f}, {0.15f, 0.28f, 0.20f}, {0.14f, 0.14f, 0.15f},
                      {0.36f, 0.23f, 0.13f}, {0.75f, 0.74f, 0.72f}, {0.18f, 0.22f, 0.36f}};
const Rgb kShutter[] = {{0.20f, 0.40f, 0.25f},
                        {0.20f, 0.30f, 0.52f},
                        {0.50f, 0.20f, 0.15f},
                        {0.45f, 0.47f, 0.48f},
                        {0.75f, 0.65f, 0.35f}};
const Rgb kDoor[] = {{0.40f, 0.25f, 0.12f}, {0.55f, 0.10f, 0.10f}, {0.10f, 0.30f, 0.20f},
                     {0.12f, 0.20f, 0.40f}, {0.08f, 0.08f, 0.09f}, {0.30f, 0.18f, 0.10f}};

}  // namespace

float facade_height(const Facade& f) {
  return f.ground_h + float(std::max(0, f.storeys - 1)) * f.storey_h + f.cornice_h;
}

// Murals: a coloured background with big shapes; `bg` scales the background.
static void paint_mural(Rng& r, float bg, Facade& f) {
  f.mural_bg = vivid(uint32_t(r.next())) * bg;
  f.mural_n = r.range(4, 7);
  for (int i = 0; i < f.mural_n; ++i) {
    MuralShape& m = f.mural_shapes[size_t(i)];
    m.kind = uint8_t(r.range(0, 3));
    m.u0 = float(r.uniform(-0.1, 0.9));
    m.v0 = float(r.uniform(-0.1, 0.9));
    m.u1 = m.u0 + float(r.uniform(0.15, 0.6));
    m.v1 = m.v0 + float(r.uniform(0.15, 0.6));
    m.colour = vivid(uint32_t(r.next()));
  }
}

namespace {

// Material: which one, and its wall (and mortar) colours.
void choose_material(Rng& r, const FacadeRequest& q, Facade& f) {
  if (q.tower) {
    f.material =
        r.chance(0.6) ? Material::Glass : (r.chance(0.5) ? Material::Stone : Material::Concrete);
  } else if (q.plain) {
    const double u = r.uniform();
    f.material = u < 0.35   ? Material::Render
                 : u < 0.65 ? Material::Concrete
                 : u < 0.9  ? Material::Brick
                            : Material::Stone;
  } else {
    const double glass = 0.04 + 0.08 * q.density, siding = 0.16 * (1.0 - q.density);
    const double u = r.uniform() * (0.30 + 0.26 + 0.14 + 0.10 + siding + glass);
    f.material = u < 0.30            ? Material::Brick
                 : u < 0.56          ? Material::Render
                 : u < 0.70          ? Material::Stone
                 : u < 0.80          ? Material::Concrete
                 : u < 0.80 + siding ? Material::Siding
                                     : Material::Glass;
  }
  switch (f.material) {
    case Material::Brick:
      f.wall = jitter(r, pick(r, kBrick), 0.08f);
      f.mortar = r.chance(0.7) ? Rgb{0.72f, 0.70f, 0.64f} : Rgb{0.36f, 0.34f, 0.32f};
      break;
    case Material::Stone:
      f.wall = jitter(r, pick(r, kStone), 0.06f);
      break;
    case Material::Render:
      f.wall = jitter(r, pick(r, kRender), 0.06f);
      break;
    case Material::Concrete:
      f.wall = jitter(r, pick(r, kConcrete), 0.06f);
      break;
    case Material::Siding:
      f.wall = jitter(r, pick(r, kSiding), 0.06f);
      break;
    case Material::Glass:
      f.wall = jitter(r, pick(r, kCurtain), 0.1f);
      break;
  }
  if (f.material != Material::Brick) f.mortar = f.wall * 0.78f;
}

// Texture scale, trim, frame, glass, shutter and door colours.
void choose_trim(Rng& r, Facade& f) {
  f.texture_scale = float(r.uniform(0.9, 1.35));
  {
    const double u = r.uniform();
    f.trim = u < 0.35  ? Rgb{0.90f, 0.88f, 0.82f}
             : u < 0.6 ? f.wall * 1.18f
             : u < 0.8 ? f.wall * 0.7f
                       : jitter(r, pick(r, kStone), 0.05f);
    f.trim = {clampf(f.trim.r, 0, 1), clampf(f.trim.g, 0, 1), clampf(f.trim.b, 0, 1)};
  }
  f.frame = r.chance(0.3) ? f.trim : pick(r, kFrame);
  f.glass = jitter(r, Rgb{0.16f, 0.20f, 0.25f}, 0.25f);
  f.shutter = pick(r, kShutter);
  f.door = pick(r, kDoor);
}

// Storeys: ground floor kind and height, storey height and count, cornice,
// string course; a tower's proportions and crown.
void choose_storeys(Rng& r, const FacadeRequest& q, Facade& f) {
  f.storey_h = float(r.uniform(3.0, 3.6));
  const double gu = r.uniform();
  const double shops = q.plain ? 0.0 : 0.3 + 0.5 * q.density;
  if (q.plain) {
    f.ground = r.chance(0.15) ? GroundFloor::Garage : GroundFloor::Plain;
    f.blank_ground = f.ground == GroundFloor::Plain && r.chance(0.6);
  } else if (gu < shops) {
    f.ground = GroundFloor::Shops;
  } else if (gu < shops + 0.07) {
    f.ground = GroundFloor::Garage;
  } else {
    f.ground = GroundFloor::Entrance;
  }
  f.ground_h = f.ground == GroundFloor::Shops ? float(r.uniform(3.9, 5.0))
                                              : f.storey_h + float(r.uniform(0.0, 0.5));
  f.cornice_h = q.plain ? float(r.uniform(0.2, 0.4)) : float(r.uniform(0.45, 1.1));
  f.storeys = std::max(1, q.storeys);
  if (q.tower) {
    f.storey_h = float(r.uniform(3.4, 4.0));
    f.ground_h = float(r.uniform(4.5, 6.0));
    const double target = r.uniform(30.0, 70.0);
    f.storeys = std::max(6, int(std::lround((target - f.ground_h - f.cornice_h) / f.storey_h)) + 1);
    f.crown = r.chance(0.5) ? vivid(uint32_t(r.next())) : f.trim;
    f.cornice_h = float(r.uniform(2.0, 3.5));
  }
  f.string_course = !q.plain && r.chance(0.5);
}

// Windows: style, bay and window sizes, sill, frame, balconies, lights;
// a tower's windows.
void choose_windows(Rng& r, const FacadeRequest& q, Facade& f) {
  {
    const double u = r.uniform();
    if (f.material == Material::Glass || (f.material == Material::Concrete && u < 0.4)) {
      f.win_style = WindowStyle::Ribbon;
    } else if (u < 0.3) {
      f.win_style = WindowStyle::Plain;
    } else if (u < 0.5) {
      f.win_style = WindowStyle::Cross;
    } else if (u < 0.64) {
      f.win_style = (f.material == Material::Brick || f.material == Material::Stone)
                        ? WindowStyle::Arched
                        : WindowStyle::Tall;
    } else if (u < 0.78) {
      f.win_style = WindowStyle::Tall;
    } else if (u < 0.9) {
      f.win_style = (f.material == Material::Render || f.material == Material::Siding)
                        ? WindowStyle::Shutters
                        : WindowStyle::Cross;
    } else {
      f.win_style = WindowStyle::Ribbon;
    }
  }
  f.bay_w = float(r.uniform(2.4, 3.8));
  f.win_w = float(r.uniform(0.36, 0.58));
  f.win_h = float(r.uniform(1.3, 1.85));
  if (f.win_style == WindowStyle::Tall) {
    f.win_w = float(r.uniform(0.3, 0.42));
    f.win_h = float(r.uniform(2.0, 2.4));
  } else if (f.win_style == WindowStyle::Ribbon) {
    f.bay_w = float(r.uniform(1.3, 2.0));
    f.win_w = float(r.uniform(0.86, 0.94));
    f.win_h = float(r.uniform(1.4, 2.0));
  } else if (f.win_style == WindowStyle::Shutters) {
    f.win_w = float(r.uniform(0.3, 0.4));
  }
  f.win_h = std::min(f.win_h, f.storey_h - 1.0f);
  f.sill = std::min(float(r.uniform(0.7, 1.0)), f.storey_h - 0.3f - f.win_h);
  f.frame_w = float(r.uniform(0.06, 0.12));
  f.balconies = (f.material == Material::Render || f.material == Material::Concrete) &&
                f.win_style != WindowStyle::Ribbon && r.chance(0.25);
  f.lit_share = float(r.uniform(0.04, 0.3));
  f.shop_unit_w = float(r.uniform(5.0, 9.0));
  if (q.tower) {
    f.bay_w =
        f.material == Material::Glass ? float(r.uniform(1.4, 1.8)) : float(r.uniform(1.8, 2.6));
    if (f.material != Material::Glass) {
      f.win_style = WindowStyle::Tall;
      f.win_w = float(r.uniform(0.45, 0.6));
      f.win_h = f.storey_h - 1.0f;
      f.sill = 0.6f;
    }
  }
}

}  // namespace

Facade make_facade(Rng& r, const FacadeRequest& q) {
  Facade f;
  f.seed = uint32_t(r.next());
  f.plain = q.plain;
  f.tower = q.tower;
  f.mural = q.mural;

  choose_material(r, q, f);
  choose_trim(r, f);
  choose_storeys(r, q, f);
  choose_windows(r, q, f);
  if (q.mural) paint_mural(r, 0.9f, f);
  return f;
}

Facade make_side_wall(Rng& r, const Facade& front, bool mural) {
  Facade s = front;
  s.seed = uint32_t(r.next());
  s.plain = true;
  s.tower = false;
  if (s.material == Material::Glass) {
    s.material = Material::Concrete;
    s.wall = jitter(r, pick(r, kConcrete), 0.05f);
  } else {
    s.wall = s.wall * float(r.uniform(0.88, 0.98));
  }
  s.mortar = front.material == Material::Brick ? front.mortar : s.wall * 0.78f;
  s.mural = mural;
  if (mural) paint_mural(r, 0.85f, s);
  return s;
}

void ColumnNoise::init(float u, float scale_u, float scale_z, uint32_t s) {
  const float x = u * scale_u;
  const float fx = std::floor(x);
  ix = int(fx);
  const float t = x - fx;
  tx = t * t * (3.f - 2.f * t);
  sz = scale_z;
  seed = s;
  iy = std::numeric_limits<int>::min();
}

float ColumnNoise::at(float z) {
  const float y = z * sz;
  const float fy = std::floor(y);
  const int j = int(fy);
  if (j != iy) {
    iy = j;
    v0 = lerpf(unit(hash2(ix, j, seed)), unit(hash2(ix + 1, j, seed)), tx);
    v1 = lerpf(unit(hash2(ix, j + 1, seed)), unit(hash2(ix + 1, j + 1, seed)), tx);
  }
  float ty = y - fy;
  ty = ty * ty * (3.f - 2.f * ty);
  return lerpf(v0, v1, ty);
}

}  // namespace stun::synth::procgen
