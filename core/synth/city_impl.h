#pragma once
// The city's internal representation, shared by the generator (city*.cpp) and
// the renderer (render*.cpp). Not part of the public API.
//
// Geometry lives on a uniform 0.5 m grid over [0, width] x [0, height]:
// every building footprint, street edge and block edge is a multiple of
// 0.5 m, so the occupancy grid represents walls exactly.

#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "core/synth/city.h"
#include "core/synth/noise.h"

namespace stun::synth {
namespace procgen {

constexpr float kCell = 0.5f;  // grid cell size, metres

enum class Material : uint8_t { Brick, Stone, Render, Concrete, Siding, Glass };
enum class GroundFloor : uint8_t { Shops, Entrance, Plain, Garage };
enum class WindowStyle : uint8_t { Plain, Cross, Arched, Tall, Shutters, Ribbon };

// A coloured shape of a mural, in face coordinates normalised to [0, 1].
struct MuralShape {
  uint8_t kind = 0;  // 0 disc, 1 rectangle, 2 diagonal band, 3 triangle
  float u0 = 0, v0 = 0, u1 = 0, v1 = 0;
  Rgb colour;
};

// Everything needed to shade one building's street facade, fixed at
// generation so per-pixel shading is arithmetic and hashes only.
struct Facade {
  uint32_t seed = 0;
  Material material = Material::Render;
  bool plain = false;  // little detail: bare wall, a door
  Rgb wall, trim, mortar, frame, glass, shutter, door;
  float texture_scale = 1.f;   // brick / stone module scale
  float ground_h = 4.f;        // ground floor height
  float storey_h = 3.2f;       // upper storeys
  int storeys = 3;             // including the ground floor
  float cornice_h = 0.6f;      // top band
  bool string_course = false;  // band above the ground floor
  float bay_w = 3.f;           // window bay width (recomputed per face length)
  float win_w = 0.5f;          // window width, fraction of the bay
  float win_h = 1.6f, sill = 0.9f;
  float frame_w = 0.1f;
  WindowStyle win_style = WindowStyle::Plain;
  bool balconies = false;
  float lit_share = 0.1f;  // windows with the lights on
  GroundFloor ground = GroundFloor::Entrance;
  bool blank_ground = false;  // plain facades: no door on this face at all
  float shop_unit_w = 7.f;
  bool tower = false;  // landmark tower: crown band, strong vertical rhythm
  Rgb crown;
  bool mural = false;  // the facade itself is a mural
  int mural_n = 0;
  std::array<MuralShape, 7> mural_shapes{};
  Rgb mural_bg;
};

struct Building {
  float x0, y0, x1, y1;  // footprint rectangle (metres)
  float height;
  int8_t fnx, fny;          // outward normal of the street facade
  int8_t f2nx, f2ny;        // second street facade of a corner building (0, 0: none)
  bool side_mural = false;  // the second face carries a mural instead of windows
  // Roof line of the street facade: 0 flat, 1 gable over the whole front,
  // 2 a rooftop structure (stair / plant housing) over u in [roof_u0, roof_u1].
  uint8_t roof = 0;
  float roof_h = 0, roof_u0 = 0, roof_u1 = 0;
  Rgb roof_colour;
  Facade facade;
  Facade side;  // plain material used on side walls (and the mural of side_mural)
};

enum class GroundKind : uint8_t { Courtyard, Road, Sidewalk, Park, Plaza, Floor };

enum class SpriteKind : uint8_t { Tree, StreetLight, ParkedCar, ParkedVan, Statue, Bench };

// A billboard object standing on the ground.
struct Sprite {
  float x, y;     // ground position
  float w, h;     // nominal width (m) and height (m)
  float heading;  // orientation (vehicles; street lights: direction of the arm)
  uint32_t seed;
  uint32_t colour;
  SpriteKind kind;
};

// Length of a face and the position u along it (from its left end seen from
// outside) of the point (hx, hy) on the face with outward normal (nx, ny).
inline float face_u(const Building& b, int nx, int ny, float hx, float hy, float& length) {
  float u;
  if (ny == -1) {
    u = hx - b.x0;
    length = b.x1 - b.x0;
  } else if (ny == 1) {
    u = b.x1 - hx;
    length = b.x1 - b.x0;
  } else if (nx == 1) {
    u = hy - b.y0;
    length = b.y1 - b.y0;
  } else {
    u = b.y1 - hy;
    length = b.y1 - b.y0;
  }
  return u < 0.f ? 0.f : (u > length ? length : u);
}

// Height of the top of a face at u: the roof line on the street facade.
inline float face_top(const Building& b, bool front, float u, float length) {
  if (!front || b.roof == 0) return b.height;
  if (b.roof == 1) {
    const float t = 1.f - std::fabs(2.f * u / length - 1.f);
    return b.height + b.roof_h * t;
  }
  return (u >= b.roof_u0 && u < b.roof_u1) ? b.height + b.roof_h : b.height;
}

}  // namespace procgen

struct City::Impl {
  CityParams params;
  std::vector<StreetSegment> streets;

  // Street lines: centre coordinates, half widths (building line) and road
  // half widths. Vertical lines run along y at x = vx[i].
  std::vector<float> vx, vhw, vrhw;
  std::vector<float> hy, hhw, hrhw;
  std::vector<uint8_t> vwide, hwide;  // avenue (double yellow, two lanes each way)
  // Existence of street pieces: vseg[i * (hy.size() - 1) + j] is the piece of
  // vertical line i between horizontal lines j and j + 1 (likewise hseg).
  std::vector<uint8_t> vseg, hseg;

  int nx = 0, ny = 0;                        // grid size (cells)
  std::vector<uint32_t> occ;                 // building index + 1, 0 = open
  std::vector<uint8_t> ground;               // procgen::GroundKind
  std::array<std::vector<uint8_t>, 4> dist;  // cells to the first building: +x, -x, +y, -y
  std::vector<int16_t> near_v;               // per grid column: nearest vertical line
  std::vector<int16_t> near_h;               // per grid row: nearest horizontal line

  std::vector<procgen::Building> buildings;

  std::vector<procgen::Sprite> sprites;
  float bin_size = 16.f;
  int bnx = 0, bny = 0;
  std::vector<uint32_t> bin_start;  // CSR: sprites of bin b are bin_items[bin_start[b] .. b+1)
  std::vector<uint32_t> bin_items;

  // Glyph atlas for signs: kGlyphs glyphs of 12 x 16 bits (rows of uint16).
  static constexpr int kGlyphs = 256, kGlyphW = 12, kGlyphH = 16;
  std::vector<uint16_t> glyphs;

  uint32_t sky_seed = 0;

  uint32_t occ_at(int ix, int iy) const {
    if (ix < 0 || iy < 0 || ix >= nx || iy >= ny) return 0;
    return occ[size_t(iy) * nx + ix];
  }
  uint32_t occ_at_m(float x, float y) const {
    return occ_at(int(std::floor(x / procgen::kCell)), int(std::floor(y / procgen::kCell)));
  }
  procgen::GroundKind ground_at(int ix, int iy) const {
    if (ix < 0 || iy < 0 || ix >= nx || iy >= ny) return procgen::GroundKind::Courtyard;
    return procgen::GroundKind(ground[size_t(iy) * nx + ix]);
  }
  bool glyph_bit(int g, int gx, int gy) const {
    return (glyphs[size_t(g) * kGlyphH + gy] >> gx) & 1;
  }
};

namespace procgen {

// Walks the grid cells a ray (ox, oy) + t (dx, dy) crosses, t in (0, tmax],
// calling visit(ix, iy, t_enter, axis, step) for each cell entered (axis 0:
// crossed an x boundary moving by step in x; 1: likewise in y) until visit
// returns false or the ray leaves the grid. t is in units of |(dx, dy)|.
template <class Visit>
inline void walk_grid(const City::Impl& c, double ox, double oy, double dx, double dy, double tmax,
                      Visit&& visit) {
  int ix = int(std::floor(ox / kCell)), iy = int(std::floor(oy / kCell));
  const int sx = dx > 0 ? 1 : -1, sy = dy > 0 ? 1 : -1;
  const double inf = 1e30;
  const double adx = std::fabs(dx), ady = std::fabs(dy);
  double tx =
      adx > 1e-12 ? (sx > 0 ? (ix + 1) * double(kCell) - ox : ox - ix * double(kCell)) / adx : inf;
  double ty =
      ady > 1e-12 ? (sy > 0 ? (iy + 1) * double(kCell) - oy : oy - iy * double(kCell)) / ady : inf;
  const double ddx = adx > 1e-12 ? kCell / adx : inf, ddy = ady > 1e-12 ? kCell / ady : inf;
  for (;;) {
    double t;
    int axis, step;
    if (tx < ty) {
      t = tx;
      tx += ddx;
      ix += sx;
      axis = 0;
      step = sx;
    } else {
      t = ty;
      ty += ddy;
      iy += sy;
      axis = 1;
      step = sy;
    }
    if (t > tmax) return;
    if (ix < 0 || iy < 0 || ix >= c.nx || iy >= c.ny) return;
    if (!visit(ix, iy, t, axis, step)) return;
  }
}

}  // namespace procgen
}  // namespace stun::synth
