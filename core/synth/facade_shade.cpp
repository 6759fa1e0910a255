// Facades, part 3 of 3 (facade_detail.h): a facade column's set-up and the
// shading of each of its pixels (materials, windows, murals, detail by
// distance).

#include <algorithm>
#include <cmath>

#include "core/synth/facade_detail.h"

namespace stun::synth::procgen {
namespace facade_detail {
namespace {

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
}  // namespace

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

namespace {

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

// A side wall or a plain front at height z: a mural, or else the wall with
// (front only) its coping and ground floor.
inline void plain_face(const City::Impl& city, FacadeColumn& c, float z, const Rgb& wall,
                       FacadeShade& s) {
  const Facade& f = *c.f;
  const float gh = f.ground_h, H = c.H;
  if (f.mural) {
    const float vv = z / std::max(H, 1.f);
    if (vv > 0.06f && vv < 0.96f && c.mural_u > 0.03f && c.mural_u < 0.97f) {
      s.albedo = mural_colour(f, c.mural_u, vv);
      s.label = PixelLabel::DistinctiveFacade;
    }
    return;
  }
  if (c.kind == FaceKind::Front) {
    if (z >= H - f.cornice_h) s.albedo = f.wall * 0.8f;  // coping
    if (z < gh) ground_floor(city, c, z, s, wall);
  }
}

// Curtain wall, an upper storey of a glass facade (zz metres into storey
// `storey`): mullions, spandrels, reflective panes.
inline void curtain_wall(FacadeColumn& c, float z, float zz, int storey, FacadeShade& s) {
  const Facade& f = *c.f;
  const float far = c.far;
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
}

// A window of an upper storey at wy (0 at the sill, 1 at the head): frame,
// mullions, pane, reveal shadow. Returns false, leaving s as it is, when the
// column's point is not in a window opening.
inline bool window_opening(const FacadeColumn& c, float wy, int storey, FacadeShade& s) {
  const Facade& f = *c.f;
  const float wh = f.win_h;
  const float far = c.far;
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
    return true;
  }
  return false;
}

// Around the windows of an upper storey (zz metres into it, wy as for
// window_opening): sill and lintel, shutters, balcony, or else the wall; all
// fade to the column's average with distance.
inline void window_surround(const FacadeColumn& c, float zz, float wy, int storey, const Rgb& wall,
                            FacadeShade& s) {
  const Facade& f = *c.f;
  const float wh = f.win_h, sill = f.sill;
  const float far = c.far;
  if (c.sill_x) {
    if (zz >= sill - 0.13f && zz < sill) {
      s.label = PixelLabel::DistinctiveFacade;
      s.albedo = mix(f.trim * (zz < sill - 0.09f ? 0.6f : 1.0f), c.average, far);
      return;
    }
    if (f.win_style != WindowStyle::Arched && (f.seed & 6) == 6 && zz >= sill + wh &&
        zz < sill + wh + 0.22f) {
      s.label = PixelLabel::DistinctiveFacade;
      s.albedo = mix(f.trim * 0.92f, c.average, far);
      return;
    }
  }
  if (c.shutter_x && wy >= 0.f && wy < 1.f) {
    s.label = PixelLabel::DistinctiveFacade;
    s.albedo = mix(f.shutter * lerpf(0.88f, fracf(zz / 0.09f) < 0.4f ? 0.75f : 1.0f, c.mid),
                   c.average, far);
    return;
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
    return;
  }
  s.albedo = mix(s.albedo, c.average, far);
}

}  // namespace
}  // namespace facade_detail

using namespace facade_detail;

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
    plain_face(city, c, z, wall, s);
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

  if (f.material == Material::Glass) {
    curtain_wall(c, z, zz, storey, s);
    return s;
  }
  if (window_opening(c, wy, storey, s)) return s;
  window_surround(c, zz, wy, storey, wall, s);
  return s;
}

}  // namespace stun::synth::procgen
