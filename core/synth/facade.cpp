#include "core/synth/facade.h"

#include <algorithm>
#include <cmath>

namespace stun::synth::procgen {
namespace {

inline float fracf(float x) { return x - std::floor(x); }

// Fraction of [a, b] covered by the bands [k P, k P + m), k integer: a box
// filtered periodic line pattern.
inline float band_cover(float a, float b, float P, float m) {
  auto F = [&](float x) {
    const float q = std::floor(x / P);
    return q * m + std::min(x - q * P, m);
  };
  return b > a ? clampf((F(b) - F(a)) / (b - a), 0.f, 1.f) : 0.f;
}

Rgb hsv(float h, float s, float v) {
  h = fracf(h) * 6.f;
  const int i = int(h);
  const float f = h - float(i);
  const float p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  switch (i) {
    case 0:
      return {v, t, p};
    case 1:
      return {q, v, p};
    case 2:
      return {p, v, t};
    case 3:
      return {p, q, v};
    case 4:
      return {t, p, v};
    default:
      return {v, p, q};
  }
}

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

// A saturated colour for signs, awnings and murals, from a hash.
Rgb vivid(uint32_t h) {
  const float hue = unit(h);
  const float s = 0.65f + 0.35f * unit(hash32(h + 1));
  const float v = 0.55f + 0.4f * unit(hash32(h + 2));
  return hsv(hue, s, v);
}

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

Facade make_facade(Rng& r, const FacadeRequest& q) {
  Facade f;
  f.seed = uint32_t(r.next());
  f.plain = q.plain;
  f.tower = q.tower;
  f.mural = q.mural;

  // Material.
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

  // Storeys.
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

  // Windows.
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

namespace {

constexpr float kPier = 0.35f;     // wall between shop units
constexpr float kSignLow = 1.05f;  // sign board from gh - 1.05 to gh - 0.25
constexpr float kSignHigh = 0.25f;
constexpr float kAwning = 0.75f;  // awning height below the sign

// Ground floor column set-up.
void ground_column(const Facade& f, float u, float L, FacadeColumn& c) {
  switch (f.ground) {
    case GroundFloor::Shops: {
      const int n = std::max(1, int(std::lround(L / f.shop_unit_w)));
      c.uw = L / float(n);
      const int ui = std::min(n - 1, int(u / c.uw));
      c.uu = u - float(ui) * c.uw;
      c.hu = hash2(ui, 77, f.seed);
      const uint32_t hu = c.hu;
      c.pier = c.uu < kPier || c.uu > c.uw - kPier;
      c.board = vivid(hu * 0x9E3779B9u + 7u);
      const bool dark_text = luma(c.board) > 0.55f || (hu & 16);
      c.text = dark_text   ? Rgb{0.06f, 0.06f, 0.07f}
               : (hu & 32) ? Rgb{0.98f, 0.96f, 0.90f}
                           : Rgb{0.98f, 0.85f, 0.25f};
      c.awning_on = (hu >> 3) % 3 != 0;
      c.awning = vivid(hu ^ 0xA5A5u);
      c.stripe = ((hu >> 6) & 1) && fracf((c.uu - kPier) / 0.55f) < 0.5f;
      const bool door_left = (hu >> 9) & 1;
      c.door_w = 1.1f;
      c.door_dx = door_left ? c.uu - kPier - 0.2f : (c.uw - kPier - 0.2f) - c.uu;
      c.door_x = c.door_dx >= 0 && c.door_dx < c.door_w;
      c.door_frame_x = c.door_dx < 0.08f || c.door_dx > c.door_w - 0.08f;
      c.shop_mullion = fracf((c.uu - kPier) / 1.5f) * 1.5f < 0.06f;
      c.shelf_col = int(std::floor(c.uu / 0.7f));
      c.interior_kind = int((hu >> 12) % 4u);
      // Sign text: glyphs centred on the board.
      const float su = c.uu - kPier, sw = c.uw - 2 * kPier, sh = kSignLow - kSignHigh;
      c.sign_border_x = su < 0.06f || su > sw - 0.06f;
      const float gh = sh * 0.66f, gw = gh * 0.72f, pitch = gw * 1.18f;
      const int max_glyphs = int((sw - 0.4f) / pitch);
      if (max_glyphs >= 1) {
        const int ng = std::max(1, max_glyphs - int(hu % 4u));
        const float text_w = float(ng) * pitch;
        const float tx = su - 0.5f * (sw - text_w);
        if (tx >= 0 && tx < text_w) {
          const int k = int(tx / pitch);
          const float gx = (tx - float(k) * pitch) / gw;
          if (gx < 1.f) {
            c.glyph =
                int(hash32(hu * 31u + uint32_t(k) * 0x2545F491u) % uint32_t(City::Impl::kGlyphs));
            c.glyph_bx = std::min(City::Impl::kGlyphW - 1, int(gx * City::Impl::kGlyphW));
          }
        }
      }
      break;
    }
    case GroundFloor::Entrance: {
      const int nb = std::max(1, int(std::lround(L / f.bay_w)));
      const float bw = L / float(nb);
      const int bi = std::min(nb - 1, int(u / bw));
      const float bu = u - float(bi) * bw;
      if (bi == int(f.seed % uint32_t(nb))) {
        c.door_w = std::min(1.4f, bw * 0.6f);
        const float x0 = 0.5f * (bw - c.door_w);
        c.door_dx = bu - x0;
        c.door_x = bu >= x0 - 0.15f && bu < x0 + c.door_w + 0.15f;
        c.gwin_x = false;
      } else {
        c.gwin_x = c.win_x;
        c.gwin_frame_x = c.frame_x;
      }
      break;
    }
    case GroundFloor::Garage: {
      const float gw = std::min(3.0f, L * 0.45f);
      const int n = std::max(1, int(L / (gw + 1.5f)));
      const float span = L / float(n);
      const int gi = std::min(n - 1, int(u / span));
      const float gu = u - float(gi) * span - 0.5f * (span - gw);
      c.door_x = gu >= 0 && gu < gw;
      c.door_frame_x = gu < 0.08f || gu > gw - 0.08f;
      c.board = (hash2(gi, 5, f.seed) & 1) ? Rgb{0.55f, 0.56f, 0.57f} : f.door * 1.4f;
      break;
    }
    case GroundFloor::Plain: {
      const float dx = u - std::min(L * 0.3f, 3.f);
      c.door_x = !f.blank_ground && dx >= 0 && dx < 1.0f;
      c.door_frame_x = dx < 0.06f || dx > 0.94f;
      break;
    }
  }
}

// The bare wall material at height z of the column.
Rgb material(FacadeColumn& c, float z, float storey_z) {
  const Facade& f = *c.f;
  const float stain = 0.93f + 0.12f * c.stain.at(z);
  Rgb w = f.wall * stain;
  switch (f.material) {
    case Material::Brick: {
      if (c.px > 0.06f) break;
      const float course = 0.078f * f.texture_scale;
      const int row = int(std::floor(z / course)), p = row & 1;
      const float cz = band_cover(z - 0.5f * c.px, z + 0.5f * c.px, course, 0.17f * course);
      const float cov = cz + (1.f - cz) * c.mjoint[p];
      const float tone =
          1.f + c.tone_amount * (0.28f * unit(hash2(c.mcol[p], row, f.seed)) - 0.14f);
      const float keep = 1.f - smoothstepf(0.035f, 0.06f, c.px);  // far: the mean colour
      const Rgb mean = mix(w, f.mortar * stain, 0.2f);
      w = mix(mean, mix(w * tone, f.mortar * stain, cov), keep);
      break;
    }
    case Material::Stone: {
      if (c.mid <= 0.f) break;
      const float ch = 0.42f * f.texture_scale;
      const int row = int(std::floor(z / ch)), p = row & 1;
      const float cz = band_cover(z - 0.5f * c.px, z + 0.5f * c.px, ch, 0.025f);
      const float cov = cz + (1.f - cz) * c.mjoint[p];
      const float tone =
          1.f + c.tone_amount * (0.16f * unit(hash2(c.mcol[p], row, f.seed)) - 0.08f);
      w = mix(w, mix(w * tone, f.mortar, cov), c.mid);
      break;
    }
    case Material::Render: {
      if (c.fine > 0.f) {
        const float g = unit(hash2(int(std::floor(c.u * 30.f)), int(std::floor(z * 30.f)), f.seed));
        w = w * (1.f + c.tone_amount * 0.05f * (g - 0.5f));
      }
      break;
    }
    case Material::Concrete: {
      w = w * (0.94f + 0.1f * c.streak.at(z));
      if (c.mid > 0.f) {
        const float tone =
            0.95f + 0.08f * unit(hash2(c.mcol[0], int(std::floor(z / 1.7f)), f.seed));
        const bool joint = c.panel_joint || (storey_z >= 0.f && storey_z < 0.03f);
        w = mix(w, joint ? w * 0.72f : w * tone, c.mid);
      }
      break;
    }
    case Material::Siding: {
      if (c.corner_board) {
        w = f.trim;
      } else {
        const float b = 0.2f * f.texture_scale;
        const float fz = z / b - std::floor(z / b);
        const float cz = band_cover(z - 0.5f * c.px, z + 0.5f * c.px, b, 0.14f * b);
        const float board = lerpf(0.94f + 0.1f * fz, 0.99f, 1.f - c.mid);
        w = w * lerpf(board, 0.7f, cz);
      }
      break;
    }
    case Material::Glass:
      break;
  }
  if (z < 0.6f) w = w * (0.86f + 0.14f * z / 0.6f);  // dirt close to the ground
  return w;
}

// Glass of a window pane: reflection of the sky, curtains, blinds, lights on.
void pane(const Facade& f, uint32_t h, float wx, float wy, FacadeShade& s) {
  const float t = unit(h);
  const Rgb refl = {0.55f, 0.62f, 0.70f};
  if (t < f.lit_share) {
    s.albedo = Rgb{0.78f, 0.66f, 0.44f} * (0.8f + 0.2f * wy);
    s.emit = Rgb{1.0f, 0.78f, 0.45f} * 0.55f;
    return;
  }
  const float u2 = unit(hash32(h ^ 0x51u));
  if (u2 < 0.22f && wy > 0.45f) {  // curtain
    s.albedo = Rgb{0.72f, 0.67f, 0.58f} * (fracf(wx * 4.f) < 0.5f ? 0.88f : 1.0f);
    return;
  }
  if (u2 > 0.85f) {  // blinds
    s.albedo = Rgb{0.8f, 0.8f, 0.76f} * (fracf(wy * 9.f) < 0.5f ? 0.55f : 0.65f);
    return;
  }
  const float r = 0.15f + 0.45f * wy * wy + 0.15f * unit(hash32(h ^ 0x77u));
  s.albedo = mix(f.glass, refl, r);
}

inline bool in_rect(float x, float y, float x0, float y0, float x1, float y1) {
  return x >= x0 && x < x1 && y >= y0 && y < y1;
}

// Murals: shapes over a background in face coordinates (uu, vv) in [0, 1].
Rgb mural_colour(const Facade& f, float uu, float vv) {
  Rgb c = f.mural_bg;
  for (int i = 0; i < f.mural_n; ++i) {
    const MuralShape& m = f.mural_shapes[size_t(i)];
    bool in = false;
    switch (m.kind) {
      case 0: {
        const float cx = 0.5f * (m.u0 + m.u1), cy = 0.5f * (m.v0 + m.v1);
        const float rx = 0.5f * (m.u1 - m.u0), ry = 0.5f * (m.v1 - m.v0);
        const float dx = (uu - cx) / rx, dy = (vv - cy) / ry;
        in = dx * dx + dy * dy < 1.f;
        break;
      }
      case 1:
        in = in_rect(uu, vv, m.u0, m.v0, m.u1, m.v1);
        break;
      case 2: {
        const float d = (uu - m.u0) - (vv - m.v0) * (m.u1 - m.u0) / (m.v1 - m.v0 + 1e-3f);
        in = std::fabs(d) < 0.06f + 0.1f * (m.u1 - m.u0);
        break;
      }
      default: {
        if (vv >= m.v0 && vv < m.v1) {
          const float t = (vv - m.v0) / (m.v1 - m.v0);
          in = std::fabs(uu - 0.5f * (m.u0 + m.u1)) < 0.5f * (m.u1 - m.u0) * (1.f - t);
        }
        break;
      }
    }
    if (in) c = m.colour;
  }
  return c;
}

void shop_front(const City::Impl& city, const FacadeColumn& c, float z, FacadeShade& s) {
  const Facade& f = *c.f;
  const float gh = f.ground_h;
  s.label = PixelLabel::DistinctiveFacade;
  const float sign_z0 = gh - kSignLow, sign_z1 = gh - kSignHigh;
  if (z >= sign_z0 && z < sign_z1) {
    const float sz = z - sign_z0, sh = sign_z1 - sign_z0;
    s.albedo = c.board;
    s.emit = c.board * 0.15f;
    if (c.sign_border_x || sz < 0.05f || sz > sh - 0.05f) {
      s.albedo = c.board * 0.55f;
      return;
    }
    if (c.glyph >= 0) {
      const float gh_g = sh * 0.66f, y0 = 0.5f * (sh - gh_g);
      const float ty = sz - y0;
      if (ty >= 0 && ty < gh_g) {
        const int by = City::Impl::kGlyphH - 1 - int(ty / gh_g * City::Impl::kGlyphH);
        if (city.glyph_bit(c.glyph, c.glyph_bx, by)) {
          const float keep = 1.f - smoothstepf(gh_g * 0.15f, gh_g * 0.5f, c.px);
          s.albedo = mix(mix(c.board, c.text, 0.35f), c.text, keep);
          s.emit = c.text * 0.2f;
        }
      }
    }
    return;
  }
  if (z >= sign_z1) {
    s.albedo = f.trim * 0.9f;
    return;
  }
  const float aw_z0 = sign_z0 - kAwning;
  if (c.awning_on && z >= aw_z0) {
    const float az = (z - aw_z0) / kAwning;
    s.albedo = (c.stripe ? Rgb{0.92f, 0.9f, 0.86f} : c.awning) * (0.75f + 0.3f * az);
    if (az < 0.18f) s.albedo = s.albedo * 0.8f;  // valance
    return;
  }
  if (z < 0.45f) {
    s.albedo = f.trim * 0.75f;
    return;
  }
  const float top = c.awning_on ? aw_z0 : sign_z0;
  if (z > top - 0.1f || z < 0.53f) {
    s.albedo = f.frame * 0.8f;
    return;
  }
  if (c.door_x && z < 2.3f) {
    s.albedo =
        (c.door_frame_x || z > 2.22f) ? f.frame * 0.7f : Rgb{0.10f, 0.11f, 0.12f} + f.glass * 0.4f;
    return;
  }
  if (c.shop_mullion) {
    s.albedo = f.frame * 0.8f;
    return;
  }
  // Display window: what is behind the glass, plus the reflection.
  const float wy = (z - 0.53f) / std::max(0.3f, top - 0.63f);
  const Rgb refl = {0.55f, 0.6f, 0.66f};
  const Rgb dark = {0.07f, 0.08f, 0.09f};
  Rgb inside = dark;
  switch (c.interior_kind) {
    case 0:
      break;   // dark shop, mostly reflection
    case 1: {  // lit interior with shelves
      const bool shelf = fracf(z / 0.5f) < 0.12f;
      inside = shelf ? Rgb{0.3f, 0.26f, 0.2f} : Rgb{0.58f, 0.52f, 0.42f};
      s.emit = inside * 0.5f;
      break;
    }
    case 2: {  // goods on shelves
      const uint32_t h = hash2(c.shelf_col, int(std::floor(z / 0.45f)), c.hu);
      if (h & 1) inside = mix(vivid(h), Rgb{0.4f, 0.4f, 0.4f}, 0.5f) * 0.55f;
      s.emit = inside * 0.3f;
      break;
    }
    default: {  // a poster in the window
      if (wy > 0.2f && wy < 0.85f && c.uu > kPier + 0.5f && c.uu < c.uw - kPier - 0.5f &&
          !c.door_x) {
        inside = mix(c.awning, c.board, wy) * 0.8f;
      }
      break;
    }
  }
  s.albedo = mix(inside, refl, (c.interior_kind == 0 ? 0.25f : 0.12f) + 0.3f * wy);
}

void ground_floor(const City::Impl& city, FacadeColumn& c, float z, FacadeShade& s,
                  const Rgb& wall) {
  const Facade& f = *c.f;
  switch (f.ground) {
    case GroundFloor::Shops:
      if (!c.pier) shop_front(city, c, z, s);
      return;
    case GroundFloor::Entrance: {
      const float gh = f.ground_h;
      if (c.door_x && z < 2.75f) {
        s.label = PixelLabel::DistinctiveFacade;
        const float dx = c.door_dx, dw = c.door_w;
        if (dx < 0 || dx >= dw || z >= 2.6f) {
          s.albedo = f.trim;  // surround
        } else if (z > 2.15f) {
          s.albedo = mix(f.glass, Rgb{0.5f, 0.55f, 0.6f}, 0.3f);  // transom
        } else {
          const float ix = std::fabs(dx - 0.5f * dw) / (0.5f * dw);
          const bool panel =
              ix > 0.15f && ix < 0.8f && ((z > 0.3f && z < 1.0f) || (z > 1.2f && z < 1.95f));
          s.albedo = panel ? f.door * 0.75f : f.door;
        }
        return;
      }
      const float sill = 1.0f, wh = std::min(f.win_h, gh - 1.6f);
      if (c.gwin_x && wh > 0.5f && z >= sill && z < sill + wh) {
        s.label = PixelLabel::DistinctiveFacade;
        if (c.gwin_frame_x || std::min(z - sill, sill + wh - z) < f.frame_w) {
          s.albedo = f.frame;
        } else {
          pane(f, hash2(c.bi, 0, f.seed), c.wx, (z - sill) / wh, s);
          if (sill + wh - z < 2.5f * f.frame_w) s.albedo = s.albedo * 0.6f;
        }
        return;
      }
      if (z < 0.5f) s.albedo = wall * 0.8f;  // plinth
      return;
    }
    case GroundFloor::Garage: {
      if (c.door_x && z < 2.8f) {
        s.label = PixelLabel::DistinctiveFacade;
        if (c.door_frame_x || z > 2.7f) {
          s.albedo = c.board * 0.6f;
        } else {
          const float rib = band_cover(z - 0.5f * c.px, z + 0.5f * c.px, 0.12f, 0.036f);
          s.albedo = c.board * lerpf(1.0f, 0.78f, rib);
        }
      }
      return;
    }
    case GroundFloor::Plain: {
      if (c.door_x && z < 2.2f) {
        s.label = PixelLabel::DistinctiveFacade;
        s.albedo = (c.door_frame_x || z > 2.14f) ? f.door * 0.6f : f.door * 0.85f;
      }
      return;
    }
  }
}

}  // namespace

void facade_column(const City::Impl& /*city*/, const Facade& f, FaceKind kind, float H, float u,
                   float L, float px, float pxu, FacadeColumn& c) {
  c = FacadeColumn{};
  c.f = &f;
  c.kind = kind;
  c.H = H;
  c.u = u;
  c.L = L;
  c.px = px;
  c.pxu = pxu;
  const float pm = std::max(px, 0.6f * pxu);
  c.fine = 1.f - smoothstepf(0.012f, 0.05f, pm);
  c.mid = 1.f - smoothstepf(0.06f, 0.3f, pm);
  c.far = smoothstepf(0.45f, 1.6f, pm);
  c.tone_amount = 1.f - smoothstepf(0.02f, 0.06f, pm);
  c.stain.init(u, 0.35f, 0.5f, f.seed);
  c.mural_u = u / std::max(L, 1.f);
  switch (f.material) {
    case Material::Brick:
    case Material::Stone: {
      const bool brick = f.material == Material::Brick;
      const float len = (brick ? 0.23f : 0.85f) * f.texture_scale;
      const float joint = brick ? 0.05f * len : 0.025f;
      for (int p = 0; p < 2; ++p) {
        const float x = u + (p ? (brick ? 0.5f : 0.45f) * len : 0.f);
        c.mcol[p] = int(std::floor(x / len));
        c.mjoint[p] = band_cover(x - 0.5f * pxu, x + 0.5f * pxu, len, joint);
      }
      break;
    }
    case Material::Concrete: {
      c.streak.init(u, 2.5f, 0.12f, f.seed + 5);
      const float pw = 1.6f * f.texture_scale;
      const float col = std::floor(u / pw);
      c.mcol[0] = int(col);
      c.panel_joint = (u / pw - col) * pw < 0.03f;
      break;
    }
    case Material::Siding:
      c.corner_board = u < 0.15f || u > L - 0.15f;
      break;
    case Material::Glass:
      c.streak.init(u, 0.08f, 0.05f, f.seed);
      break;
    default:
      break;
  }
  if (kind == FaceKind::Side) return;

  // Window bays spread evenly over the face.
  const int nb = std::max(1, int(std::lround(L / f.bay_w)));
  const float bw = L / float(nb);
  c.bi = std::min(nb - 1, int(u / bw));
  c.bu = u - float(c.bi) * bw;
  c.ww = f.win_w * bw;
  c.x0 = 0.5f * (bw - c.ww);
  c.wx = (c.bu - c.x0) / c.ww;
  c.win_x = c.wx >= 0.f && c.wx < 1.f;
  const float fx = std::min(c.wx, 1.f - c.wx) * c.ww;
  c.frame_x = fx < f.frame_w;
  if (f.win_style == WindowStyle::Cross) {
    c.mullion_x = std::fabs(c.wx - 0.5f) * c.ww < f.frame_w * 0.45f;
  } else if (f.win_style == WindowStyle::Tall || f.win_style == WindowStyle::Shutters) {
    c.mullion_x = std::fabs(c.wx - 0.5f) * c.ww < f.frame_w * 0.4f;
  }
  c.sill_x = c.bu >= c.x0 - 0.1f && c.bu < c.x0 + c.ww + 0.1f;
  const float sw = c.ww * 0.5f;
  c.shutter_x =
      f.win_style == WindowStyle::Shutters &&
      ((c.bu >= c.x0 - sw && c.bu < c.x0) || (c.bu >= c.x0 + c.ww && c.bu < c.x0 + c.ww + sw));
  c.balcony_x = f.balconies && c.bu >= c.x0 - 0.35f && c.bu < c.x0 + c.ww + 0.35f;
  {
    const float pp = std::max(px / 0.13f, 1e-3f);
    const float d = std::fabs(fracf(u / 0.13f) - 0.5f);
    c.rail_bar = clampf((0.12f + 0.5f * pp - d) / pp, 0.f, 1.f) > 0.5f;
  }
  const float coverage = f.win_w * f.win_h / f.storey_h;
  const Rgb wall = f.wall * 0.99f;
  c.average = mix(wall, f.glass * 1.6f, coverage * 0.8f);
  c.curtain_mullion = fracf(u / bw) * bw < 0.1f;
  ground_column(f, u, L, c);
}

FacadeShade shade_facade(const City::Impl& city, FacadeColumn& c, float z) {
  const Facade& f = *c.f;
  FacadeShade s;
  s.emit = {0, 0, 0};
  s.label = PixelLabel::PlainWall;
  const float gh = f.ground_h, sh = f.storey_h, H = c.H;
  const float upper_z = z - gh;
  const int storey = upper_z >= 0 ? int(upper_z / sh) : -1;
  const float storey_z = upper_z >= 0 ? upper_z - float(storey) * sh : -1.f;
  const Rgb wall = material(c, z, storey_z);
  s.albedo = wall;

  if (c.kind == FaceKind::Side || f.plain) {
    if (f.mural) {
      const float vv = z / std::max(H, 1.f);
      if (vv > 0.06f && vv < 0.96f && c.mural_u > 0.03f && c.mural_u < 0.97f) {
        s.albedo = mural_colour(f, c.mural_u, vv);
        s.label = PixelLabel::DistinctiveFacade;
      }
      return s;
    }
    if (c.kind == FaceKind::Front) {
      if (z >= H - f.cornice_h) s.albedo = f.wall * 0.8f;  // coping
      if (z < gh) ground_floor(city, c, z, s, wall);
    }
    return s;
  }

  // Cornice / tower crown.
  if (z >= H - f.cornice_h) {
    s.label = PixelLabel::DistinctiveFacade;
    const float t = (z - (H - f.cornice_h)) / f.cornice_h;
    if (f.tower) {
      s.albedo = f.crown * (fracf(c.u / 1.2f) < 0.15f ? 0.7f : 1.0f);
    } else if (t < 0.18f) {
      s.albedo = f.trim * 0.55f;  // shadow line under the overhang
    } else if (t < 0.6f && (f.seed & 1) && fracf(c.u / 0.4f) < 0.45f) {
      s.albedo = f.trim * lerpf(0.9f, 0.78f, c.mid);  // dentils
    } else {
      s.albedo = f.trim * (t > 0.85f ? 1.05f : 0.95f);
    }
    return s;
  }
  if (f.string_course && z >= gh - 0.28f && z < gh) {
    s.label = PixelLabel::DistinctiveFacade;
    s.albedo = f.trim * (z < gh - 0.22f ? 0.65f : 0.95f);
    return s;
  }
  if (f.mural && z >= gh) {
    const float vv = (z - gh) / std::max(H - f.cornice_h - gh, 1.f);
    if (c.mural_u > 0.03f && c.mural_u < 0.97f && vv < 0.97f) {
      s.albedo = mural_colour(f, c.mural_u, vv);
      s.label = PixelLabel::DistinctiveFacade;
    }
    return s;
  }
  if (z < gh) {
    ground_floor(city, c, z, s, wall);
    if (f.tower && s.label == PixelLabel::PlainWall && f.material == Material::Glass) {
      s.albedo = f.frame * 0.6f;
    }
    return s;
  }
  if (storey >= f.storeys - 1) return s;  // parapet above the last storey

  const float zz = storey_z;
  const float wh = f.win_h, sill = f.sill;
  const float wy = (zz - sill) / wh;
  const float far = c.far;

  if (f.material == Material::Glass) {
    // Curtain wall: mullions, spandrels, reflective panes.
    s.label = PixelLabel::DistinctiveFacade;
    if (c.curtain_mullion || zz < 0.75f) {
      s.albedo = zz < 0.75f ? f.wall * 0.75f : Rgb{0.62f, 0.64f, 0.66f};
    } else {
      const float big = c.streak.at(z);
      const uint32_t ph = hash2(c.bi, storey, f.seed);
      s.albedo = f.wall * (0.8f + 0.5f * big + 0.12f * unit(ph));
      if (unit(ph) < f.lit_share * 0.5f) s.emit = Rgb{0.9f, 0.85f, 0.7f} * 0.3f;
    }
    s.albedo = mix(s.albedo, f.wall * 1.1f, far * 0.6f);
    return s;
  }

  bool in_window = c.win_x && wy >= 0.f && wy < 1.f;
  float arch_y = 1.f;
  if (in_window && f.win_style == WindowStyle::Arched) {
    const float a = std::min(0.5f * c.ww / wh, 0.45f);
    arch_y = 1.f - a;
    if (wy > arch_y) {
      const float dx = (c.wx - 0.5f) * 2.f, dy = (wy - arch_y) / a;
      in_window = dx * dx + dy * dy < 1.f;
    }
  }
  if (in_window) {
    s.label = PixelLabel::DistinctiveFacade;
    const float fy = std::min(wy, 1.f - wy) * wh;
    const float fw = f.frame_w;
    bool frame = c.frame_x || fy < fw || c.mullion_x;
    if (f.win_style == WindowStyle::Cross) {
      frame = frame || std::fabs(wy - 0.62f) * wh < fw * 0.45f;
    } else if (f.win_style == WindowStyle::Arched) {
      frame = frame || std::fabs(wy - arch_y) * wh < fw * 0.45f;
    }
    if (frame) {
      s.albedo = f.frame;
    } else {
      pane(f, hash2(c.bi, storey, f.seed), c.wx, wy, s);
      if ((1.f - wy) * wh < 2.5f * fw) s.albedo = s.albedo * 0.55f;  // reveal shadow
    }
    s.albedo = mix(s.albedo, c.average, far);
    return s;
  }
  if (c.sill_x) {
    if (zz >= sill - 0.13f && zz < sill) {
      s.label = PixelLabel::DistinctiveFacade;
      s.albedo = mix(f.trim * (zz < sill - 0.09f ? 0.6f : 1.0f), c.average, far);
      return s;
    }
    if (f.win_style != WindowStyle::Arched && (f.seed & 6) == 6 && zz >= sill + wh &&
        zz < sill + wh + 0.22f) {
      s.label = PixelLabel::DistinctiveFacade;
      s.albedo = mix(f.trim * 0.92f, c.average, far);
      return s;
    }
  }
  if (c.shutter_x && wy >= 0.f && wy < 1.f) {
    s.label = PixelLabel::DistinctiveFacade;
    s.albedo = mix(f.shutter * lerpf(0.88f, fracf(zz / 0.09f) < 0.4f ? 0.75f : 1.0f, c.mid),
                   c.average, far);
    return s;
  }
  if (c.balcony_x && zz < 1.05f && (c.bi + storey) % 2 == 0) {
    s.label = PixelLabel::DistinctiveFacade;
    if (zz < 0.16f) {
      s.albedo = f.trim * 0.85f;
    } else if (zz > 0.95f || c.rail_bar) {
      s.albedo = {0.12f, 0.12f, 0.13f};
    } else {
      s.albedo = wall * 0.8f;  // seen through the railing
    }
    s.albedo = mix(s.albedo, c.average, far);
    return s;
  }
  s.albedo = mix(s.albedo, c.average, far);
  return s;
}

}  // namespace stun::synth::procgen
