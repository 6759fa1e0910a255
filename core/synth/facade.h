#pragma once
// Building facades: their style, chosen once per building at generation, and
// the per-pixel shading of a point (u, z) of a face, which is arithmetic and
// integer hashes only (no allocation, no tables beyond the glyph atlas).

#include <limits>

#include "core/synth/city_impl.h"

namespace stun::synth::procgen {

// What the generator knows about a building when it picks its facade.
struct FacadeRequest {
  float frontage = 10.f;  // metres along the street
  int storeys = 3;
  bool tower = false;    // landmark tower (30-70 m)
  bool plain = false;    // a plain facade: little detail
  bool mural = false;    // the front is a mural
  float density = 0.5f;  // 0 residential edge .. 1 downtown
};

// Picks a facade; sets storey heights, so the building height follows.
Facade make_facade(Rng& rng, const FacadeRequest& req);

// The material-only style used on side walls, derived from the front.
Facade make_side_wall(Rng& rng, const Facade& front, bool mural);

// Total height of a facade's building (ground floor + storeys + cornice).
float facade_height(const Facade& f);

// One shaded facade point before lighting.
struct FacadeShade {
  Rgb albedo;
  Rgb emit;  // light of its own (lit windows, shop interiors), shown at dusk
  PixelLabel label;
};

enum class FaceKind : uint8_t { Front, Side };

// Value noise along one image column: u fixed, z varying; the lattice row
// is cached, so consecutive rows cost a few multiplications.
struct ColumnNoise {
  void init(float u, float scale_u, float scale_z, uint32_t seed);
  float at(float z);
  int ix = 0, iy = std::numeric_limits<int>::min();
  float tx = 0, sz = 1;
  uint32_t seed = 0;
  float v0 = 0, v1 = 0;
};

// Everything about one facade column (fixed u) that does not depend on the
// height: computed once per wall hit, then shade_facade runs per pixel.
struct FacadeColumn {
  const Facade* f = nullptr;
  FaceKind kind = FaceKind::Front;
  float H = 0, u = 0, L = 0, px = 0, pxu = 0;
  float fine = 0, mid = 0, far = 0;  // level-of-detail weights
  ColumnNoise stain, streak;
  // Masonry: the brick / block column for even and odd courses.
  int mcol[2] = {0, 0};
  float mjoint[2] = {0, 0};  // coverage of the vertical joints in this column
  float tone_amount = 0;     // per-brick tone variation (fades when bricks get small)
  bool panel_joint = false, corner_board = false;
  // Upper storeys: bay and window position across.
  int bi = 0;
  float bu = 0, ww = 0, x0 = 0, wx = 0;
  bool win_x = false, sill_x = false, shutter_x = false, balcony_x = false, rail_bar = false;
  bool mullion_x = false, frame_x = false;
  Rgb average;
  bool curtain_mullion = false;
  // Ground floor.
  bool pier = false;
  uint32_t hu = 0;  // shop unit hash
  float uu = 0, uw = 0;
  Rgb board, text, awning;
  bool awning_on = false, stripe = false, door_x = false, door_frame_x = false,
       shop_mullion = false;
  int glyph = -1, glyph_bx = 0;
  bool sign_border_x = false;
  int interior_kind = 0;
  int shelf_col = 0;
  float door_dx = 0, door_w = 0;
  bool gwin_x = false, gwin_frame_x = false;
  float mural_u = 0;
};

// Column set-up for the point u metres from the left end of a face of
// length L; px is the pixel footprint in metres vertically, pxu along the
// face (larger on oblique walls). Sub-pixel texture is box filtered or
// fades to its mean.
void facade_column(const City::Impl& city, const Facade& f, FaceKind kind, float height, float u,
                   float length, float px, float pxu, FacadeColumn& col);

// Shades the point z metres above the ground of a prepared column.
FacadeShade shade_facade(const City::Impl& city, FacadeColumn& col, float z);

}  // namespace stun::synth::procgen
