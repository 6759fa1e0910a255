#pragma once
// Internal to the city generator, which is five files: city.cpp runs the
// generation (Generator::run) and answers the public City queries,
// city_streets.cpp lays out the streets, the blocks between them and the
// ground they pave, city_buildings.cpp lines the blocks with buildings,
// city_objects.cpp places the trees, street lights, parked vehicles, statues
// and benches, city_glyphs.cpp draws the signs' glyph atlas. What more than
// one of them uses is here.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "core/synth/city_impl.h"

namespace stun::synth::procgen::city_detail {

inline float snap(double v) { return float(std::round(v / kCell) * kCell); }

inline int to_cell(float v) { return int(std::floor(v / kCell + 0.5f)); }  // for multiples of 0.5 m

enum class BlockKind : uint8_t { Buildings, Park, Plaza };

struct Block {
  float x0, y0, x1, y1;
  BlockKind kind;
};

struct Lines {
  std::vector<float> pos, hw, rhw;
  std::vector<uint8_t> wide;
};

// Street centre lines across one axis, city_streets.cpp.
Lines make_lines(Rng& r, double extent, const CityParams& p);

class Generator {
 public:
  explicit Generator(const CityParams& p) : p_(p), rng_(mix_seed(p.seed, 0xC1770001ull)) {}

  std::unique_ptr<City::Impl> run();  // city.cpp

 private:
  size_t cell(int ix, int iy) const { return size_t(iy) * c_->nx + ix; }

  template <class F>
  void for_cells(float x0, float y0, float x1, float y1, F&& f) {
    const int i0 = std::max(0, to_cell(x0)), i1 = std::min(c_->nx, to_cell(x1));
    const int j0 = std::max(0, to_cell(y0)), j1 = std::min(c_->ny, to_cell(y1));
    for (int j = j0; j < j1; ++j)
      for (int i = i0; i < i1; ++i) f(i, j);
  }

  void fill_ground(float x0, float y0, float x1, float y1, GroundKind k) {
    for_cells(x0, y0, x1, y1, [&](int i, int j) { c_->ground[cell(i, j)] = uint8_t(k); });
  }

  // city_streets.cpp
  Block interior_block(int bi, int bj) const;
  void make_blocks();
  void raster_streets();
  void nearest_lines();
  void list_streets();

  // city_buildings.cpp
  float density(float x, float y) const;
  bool faces_street(float x, float y) const;
  int add_building(float x0, float y0, float x1, float y1, int nx, int ny, float frontage);
  std::vector<std::pair<float, float>> frontages(float a0, float a1);
  void line_block(const Block& b);
  void compute_distances();

  // city_objects.cpp
  bool free_ground(float x, float y, bool sidewalk_only) const;
  uint32_t car_colour();
  void add_tree(float x, float y, float scale);
  void street_side(bool vertical, float centre, float rhw, float a0, float a1, int side);
  void place_street_objects();
  void place_block_objects();
  void bin_sprites();

  // city_glyphs.cpp
  void make_glyphs();

  CityParams p_;
  Rng rng_;
  std::unique_ptr<City::Impl> c_;
  int nv_ = 0, nh_ = 0;
  float density_centre_x_ = 0, density_centre_y_ = 0;
  std::vector<Block> blocks_;
};

}  // namespace stun::synth::procgen::city_detail
