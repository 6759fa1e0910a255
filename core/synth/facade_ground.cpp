// Facades, part 2 of 3 (facade_detail.h): the ground floor of a facade
// column (shops with signs, awnings and windows; entrances; garages).

#include <algorithm>
#include <cmath>

#include "core/synth/facade_detail.h"

namespace stun::synth::procgen::facade_detail {
namespace {

constexpr float kPier = 0.35f;     // wall between shop units
constexpr float kSignLow = 1.05f;  // sign board from gh - 1.05 to gh - 0.25
constexpr float kSignHigh = 0.25f;
constexpr float kAwning = 0.75f;  // awning height below the sign

}  // namespace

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

namespace {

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

}  // namespace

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

}  // namespace stun::synth::procgen::facade_detail
