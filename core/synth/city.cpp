#include "core/synth/city.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "core/synth/city_impl.h"
#include "core/synth/facade.h"
#include "core/util/error.h"

namespace stun::synth {
using namespace procgen;
namespace {

constexpr float kPi = 3.14159265358979f;
constexpr float kBand = 24.f;  // depth of the building band outside the outermost streets

float snap(double v) { return float(std::round(v / kCell) * kCell); }

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}
int to_cell(float v) { return int(std::floor(v / kCell + 0.5f)); }  // for multiples of 0.5 m

enum class BlockKind : uint8_t { Buildings, Park, Plaza };

struct Block {
  float x0, y0, x1, y1;
  BlockKind kind;
};

struct Lines {
  std::vector<float> pos, hw, rhw;
  std::vector<uint8_t> wide;
};

// Street centre lines across one axis: jittered spacing, some avenues.
Lines make_lines(Rng& r, double extent, const CityParams& p) {
  const float base = float(std::round(p.street_width_m));  // whole metres: half widths on the grid
  auto width = [&](bool& wide) {
    wide = r.chance(0.2);
    return wide ? float(std::round(base * 1.45)) : base;
  };
  Lines lines;
  bool wide = false;
  float w = width(wide);
  float x = snap(kBand + 0.5 * w + r.uniform(0.0, 6.0));
  for (;;) {
    lines.pos.push_back(x);
    lines.hw.push_back(0.5f * w);
    const float sidewalk = snap(std::clamp(0.21 * w, 2.0, 4.5));
    lines.rhw.push_back(0.5f * w - sidewalk);
    lines.wide.push_back(wide);
    bool next_wide = false;
    const float nw = width(next_wide);
    const float spacing = snap(r.uniform(p.block_min_m, p.block_max_m) + 0.5 * (w + nw) - base);
    const float nx = x + spacing;
    if (nx + 0.5f * nw + kBand > extent) break;
    x = nx;
    w = nw;
    wide = next_wide;
  }
  return lines;
}

class Generator {
 public:
  explicit Generator(const CityParams& p) : p_(p), rng_(mix_seed(p.seed, 0xC1770001ull)) {}

  std::unique_ptr<City::Impl> run() {
    c_ = std::make_unique<City::Impl>();
    c_->params = p_;
    c_->sky_seed = uint32_t(mix_seed(p_.seed, 0x5C1Eull));
    c_->nx = int(std::ceil(p_.width_m / kCell));
    c_->ny = int(std::ceil(p_.height_m / kCell));
    const size_t cells = size_t(c_->nx) * size_t(c_->ny);
    c_->occ.assign(cells, 0);
    c_->ground.assign(cells, uint8_t(GroundKind::Courtyard));

    Lines vl = make_lines(rng_, p_.width_m, p_);
    Lines hl = make_lines(rng_, p_.height_m, p_);
    if (vl.pos.size() < 2 || hl.pos.size() < 2) {
      throw StunError("the city (" + num(p_.width_m) + " x " + num(p_.height_m) +
                      " m) is too small for two streets each way with blocks of " +
                      num(p_.block_min_m) + " m");
    }
    c_->vx = vl.pos;
    c_->vhw = vl.hw;
    c_->vrhw = vl.rhw;
    c_->vwide = vl.wide;
    c_->hy = hl.pos;
    c_->hhw = hl.hw;
    c_->hrhw = hl.rhw;
    c_->hwide = hl.wide;
    nv_ = int(c_->vx.size());
    nh_ = int(c_->hy.size());
    c_->vseg.assign(size_t(nv_) * (nh_ - 1), 1);
    c_->hseg.assign(size_t(nh_) * (nv_ - 1), 1);

    density_centre_x_ = float(p_.width_m * rng_.uniform(0.35, 0.65));
    density_centre_y_ = float(p_.height_m * rng_.uniform(0.35, 0.65));

    make_blocks();
    raster_streets();
    for (const Block& b : blocks_) line_block(b);
    compute_distances();
    nearest_lines();
    place_street_objects();
    place_block_objects();
    bin_sprites();
    make_glyphs();
    list_streets();
    return std::move(c_);
  }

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

  Block interior_block(int bi, int bj) const {
    return {c_->vx[bi] + c_->vhw[bi], c_->hy[bj] + c_->hhw[bj], c_->vx[bi + 1] - c_->vhw[bi + 1],
            c_->hy[bj + 1] - c_->hhw[bj + 1], BlockKind::Buildings};
  }

  float density(float x, float y) const {
    const float dx = x - density_centre_x_, dy = y - density_centre_y_;
    const float sigma = 0.33f * float(std::max(p_.width_m, p_.height_m));
    const float d = std::exp(-(dx * dx + dy * dy) / (2.f * sigma * sigma));
    const float n = value_noise(x / 180.f, y / 180.f, uint32_t(p_.seed) ^ 0xD3u);
    return clampf(0.1f + 0.8f * d + 0.3f * (n - 0.5f), 0.f, 1.f);
  }

  // Interior blocks, some merged into one by removing the street piece
  // between them (the street stops at a T junction), some left open as
  // parks and plazas; and the band of buildings around the outer streets.
  void make_blocks() {
    const int bx = nv_ - 1, by = nh_ - 1;
    std::vector<int> partner(size_t(bx) * by, -1);
    struct Cand {
      bool vertical;
      int i, j;
    };
    std::vector<Cand> cands;
    for (int i = 1; i + 1 < nv_; ++i)
      for (int j = 0; j < by; ++j) cands.push_back({true, i, j});
    for (int j = 1; j + 1 < nh_; ++j)
      for (int i = 0; i < bx; ++i) cands.push_back({false, i, j});
    for (size_t k = cands.size(); k > 1; --k) std::swap(cands[k - 1], cands[rng_.next() % k]);
    for (const Cand& cd : cands) {
      if (!rng_.chance(0.08)) continue;
      int a, b;
      if (cd.vertical) {  // piece of vertical line i between rows j, j+1: blocks (i-1, j), (i, j)
        a = cd.j * bx + cd.i - 1;
        b = cd.j * bx + cd.i;
      } else {  // piece of horizontal line j between columns i, i+1: blocks (i, j-1), (i, j)
        a = (cd.j - 1) * bx + cd.i;
        b = cd.j * bx + cd.i;
      }
      if (partner[size_t(a)] >= 0 || partner[size_t(b)] >= 0) continue;
      partner[size_t(a)] = b;
      partner[size_t(b)] = a;
      if (cd.vertical) {
        c_->vseg[size_t(cd.i) * by + cd.j] = 0;
      } else {
        c_->hseg[size_t(cd.j) * bx + cd.i] = 0;
      }
    }
    for (int bj = 0; bj < by; ++bj) {
      for (int bi = 0; bi < bx; ++bi) {
        const int id = bj * bx + bi;
        const int other = partner[size_t(id)];
        if (other >= 0 && other < id) continue;
        Block b = interior_block(bi, bj);
        if (other >= 0) {
          const Block o = interior_block(other % bx, other / bx);
          b = {std::min(b.x0, o.x0), std::min(b.y0, o.y0), std::max(b.x1, o.x1),
               std::max(b.y1, o.y1), BlockKind::Buildings};
        }
        const double u = rng_.uniform();
        const double park = other >= 0 ? 0.3 : 0.05, plaza = other >= 0 ? 0.12 : 0.04;
        b.kind = u < park           ? BlockKind::Park
                 : u < park + plaza ? BlockKind::Plaza
                                    : BlockKind::Buildings;
        blocks_.push_back(b);
      }
    }
    // The outer band, cut into cells at the street lines.
    auto intervals = [](const std::vector<float>& pos, const std::vector<float>& hw,
                        double extent) {
      std::vector<std::pair<float, float>> out;
      out.push_back({0.f, pos[0] - hw[0]});
      for (size_t i = 0; i < pos.size(); ++i) {
        out.push_back({pos[i] - hw[i], pos[i] + hw[i]});
        if (i + 1 < pos.size()) out.push_back({pos[i] + hw[i], pos[i + 1] - hw[i + 1]});
      }
      out.push_back({pos.back() + hw.back(), float(extent)});
      return out;
    };
    const auto xi = intervals(c_->vx, c_->vhw, p_.width_m);
    const auto yi = intervals(c_->hy, c_->hhw, p_.height_m);
    for (size_t b = 0; b < yi.size(); ++b) {
      for (size_t a = 0; a < xi.size(); ++a) {
        if (a != 0 && a + 1 != xi.size() && b != 0 && b + 1 != yi.size()) continue;
        blocks_.push_back(
            {xi[a].first, yi[b].first, xi[a].second, yi[b].second, BlockKind::Buildings});
      }
    }
  }

  void raster_streets() {
    const int by = nh_ - 1, bx = nv_ - 1;
    for (const Block& b : blocks_) {
      if (b.kind == BlockKind::Park) fill_ground(b.x0, b.y0, b.x1, b.y1, GroundKind::Park);
      if (b.kind == BlockKind::Plaza) fill_ground(b.x0, b.y0, b.x1, b.y1, GroundKind::Plaza);
    }
    for (int pass = 0; pass < 2; ++pass) {
      const GroundKind k = pass == 0 ? GroundKind::Sidewalk : GroundKind::Road;
      for (int i = 0; i < nv_; ++i) {
        for (int j = 0; j < by; ++j) {
          if (!c_->vseg[size_t(i) * by + j]) continue;
          const float hw = pass == 0 ? c_->vhw[i] : c_->vrhw[i];
          const float e0 = pass == 0 ? c_->hhw[j] : c_->hrhw[j];
          const float e1 = pass == 0 ? c_->hhw[j + 1] : c_->hrhw[j + 1];
          fill_ground(c_->vx[i] - hw, c_->hy[j] - e0, c_->vx[i] + hw, c_->hy[j + 1] + e1, k);
        }
      }
      for (int j = 0; j < nh_; ++j) {
        for (int i = 0; i < bx; ++i) {
          if (!c_->hseg[size_t(j) * bx + i]) continue;
          const float hw = pass == 0 ? c_->hhw[j] : c_->hrhw[j];
          const float e0 = pass == 0 ? c_->vhw[i] : c_->vrhw[i];
          const float e1 = pass == 0 ? c_->vhw[i + 1] : c_->vrhw[i + 1];
          fill_ground(c_->vx[i] - e0, c_->hy[j] - hw, c_->vx[i + 1] + e1, c_->hy[j] + hw, k);
        }
      }
    }
  }

  bool faces_street(float x, float y) const {
    const int ix = int(std::floor(x / kCell)), iy = int(std::floor(y / kCell));
    const GroundKind k = c_->ground_at(ix, iy);
    return k == GroundKind::Sidewalk || k == GroundKind::Road;
  }

  int add_building(float x0, float y0, float x1, float y1, int nx, int ny, float frontage) {
    const float cx = 0.5f * (x0 + x1), cy = 0.5f * (y0 + y1);
    const float dens = density(cx, cy);
    Building b{};
    b.x0 = x0;
    b.y0 = y0;
    b.x1 = x1;
    b.y1 = y1;
    b.fnx = int8_t(nx);
    b.fny = int8_t(ny);
    b.f2nx = b.f2ny = 0;
    FacadeRequest q;
    q.frontage = frontage;
    q.density = dens;
    const float depth = (nx != 0) ? (x1 - x0) : (y1 - y0);
    q.tower = frontage >= 10.f && depth >= 12.f && rng_.chance(0.01 + 0.05 * dens);
    q.plain = !q.tower && rng_.chance(0.18);
    const int st =
        2 + int(std::floor(dens * 5.5f * float(rng_.uniform(0.6, 1.25)) + rng_.uniform(0.0, 1.3)));
    q.storeys = std::clamp(st, 2, 8);
    q.mural = !q.tower && !q.plain && q.storeys <= 5 && rng_.chance(0.035);
    b.facade = make_facade(rng_, q);
    b.height = facade_height(b.facade);
    b.side = make_side_wall(rng_, b.facade, false);
    // Roof line: gables on small houses, rooftop structures on larger ones.
    const Material m = b.facade.material;
    if (!q.tower && !q.plain && q.storeys <= 4 && frontage <= 14.f &&
        (m == Material::Siding || m == Material::Brick || m == Material::Render) &&
        rng_.chance(0.3)) {
      b.roof = 1;
      b.roof_h = std::min(4.5f, frontage * float(rng_.uniform(0.22, 0.36)));
    } else if (!q.plain && frontage >= 9.f && rng_.chance(0.22)) {
      b.roof = 2;
      const float w = std::min(frontage * 0.5f, float(rng_.uniform(3.0, 6.5)));
      b.roof_u0 = float(rng_.uniform(0.15 * frontage, 0.85 * frontage - w));
      b.roof_u1 = b.roof_u0 + w;
      b.roof_h = float(rng_.uniform(2.2, 3.6));
    }
    b.roof_colour =
        b.roof == 1 ? b.facade.wall * 0.92f : b.facade.wall * 0.5f + Rgb{0.25f, 0.25f, 0.25f};
    const uint32_t id = uint32_t(c_->buildings.size());
    for_cells(x0, y0, x1, y1, [&](int i, int j) {
      uint32_t& o = c_->occ[cell(i, j)];
      if (o == 0) {
        o = id + 1;
        c_->ground[cell(i, j)] = uint8_t(GroundKind::Floor);
      }
    });
    c_->buildings.push_back(b);
    return int(id);
  }

  // Splits [a0, a1] into frontages of 6-25 m, with an occasional gap.
  std::vector<std::pair<float, float>> frontages(float a0, float a1) {
    std::vector<std::pair<float, float>> out;
    float a = a0;
    while (a1 - a >= 3.9f) {
      const float rem = a1 - a;
      float w = snap(6.0 + 19.0 * std::pow(rng_.uniform(), 1.6));
      if (rem - w < 6.f) w = rem <= 26.f ? rem : snap(0.5 * rem);
      out.push_back({a, a + w});
      a += w;
      if (a1 - a > 14.f && rng_.chance(0.06)) a += snap(rng_.uniform(2.0, 4.5));
    }
    if (!out.empty() && out.back().second == a && a < a1) out.back().second = a1;
    return out;
  }

  // Lines the street sides of a block with buildings fronting the sidewalk.
  void line_block(const Block& b) {
    if (b.kind != BlockKind::Buildings) return;
    const float w = b.x1 - b.x0, h = b.y1 - b.y0;
    if (w < 2.f || h < 2.f) return;
    auto faces_side = [&](int side) {
      int n = 0;
      for (float t : {0.2f, 0.5f, 0.8f}) {
        const float x = side < 2 ? b.x0 + t * w : (side == 2 ? b.x0 - 0.25f : b.x1 + 0.25f);
        const float y = side < 2 ? (side == 0 ? b.y0 - 0.25f : b.y1 + 0.25f) : b.y0 + t * h;
        n += faces_street(x, y);
      }
      return n >= 2;
    };
    const bool fs = faces_side(0), fn = faces_side(1), fw = faces_side(2), fe = faces_side(3);
    if (!fs && !fn && !fw && !fe) {
      // A corner of the outer band: one filler building with plain walls.
      const int id = add_building(b.x0, b.y0, b.x1, b.y1, 0, 0, w);
      c_->buildings[size_t(id)].facade.plain = true;
      return;
    }
    const float max_sn = (fs && fn) ? 0.5f * h - 0.5f : h - 0.5f;
    const float max_we = (fw && fe) ? 0.5f * w - 0.5f : w - 0.5f;
    auto depth = [&](float max_d) {
      return std::max(4.f, std::min(max_d, snap(rng_.uniform(8.0, 20.0))));
    };
    // Corner depths and building ids: [side][0 = low end, 1 = high end].
    float cdepth[2][2] = {{0, 0}, {0, 0}};
    int cid[2][2] = {{-1, -1}, {-1, -1}};
    for (int side = 0; side < 2; ++side) {
      if (side == 0 ? !fs : !fn) continue;
      const auto fr = frontages(b.x0, b.x1);
      for (size_t k = 0; k < fr.size(); ++k) {
        float d = depth(max_sn);
        const float y0 = side == 0 ? b.y0 : b.y1 - d, y1 = side == 0 ? b.y0 + d : b.y1;
        const int id = add_building(fr[k].first, y0, fr[k].second, y1, 0, side == 0 ? -1 : 1,
                                    fr[k].second - fr[k].first);
        if (k == 0 && fr[k].first == b.x0) {
          cdepth[side][0] = d;
          cid[side][0] = id;
        }
        if (k + 1 == fr.size() && fr[k].second == b.x1) {
          cdepth[side][1] = d;
          cid[side][1] = id;
        }
      }
    }
    for (int side = 2; side < 4; ++side) {
      if (side == 2 ? !fw : !fe) continue;
      const int end = side == 2 ? 0 : 1;
      const float a0 = b.y0 + cdepth[0][end], a1 = b.y1 - cdepth[1][end];
      const auto fr = frontages(a0, a1);
      for (const auto& f : fr) {
        const float d = depth(max_we);
        const float x0 = side == 2 ? b.x0 : b.x1 - d, x1 = side == 2 ? b.x0 + d : b.x1;
        add_building(x0, f.first, x1, f.second, side == 2 ? -1 : 1, 0, f.second - f.first);
      }
      // Corner buildings of the south and north sides front this street too.
      for (int sn = 0; sn < 2; ++sn) {
        const int id = cid[sn][end];
        if (id < 0) continue;
        Building& cb = c_->buildings[size_t(id)];
        cb.f2nx = int8_t(side == 2 ? -1 : 1);
        cb.f2ny = 0;
        if (!cb.facade.tower && rng_.chance(0.2)) {
          cb.side_mural = true;
          cb.side = make_side_wall(rng_, cb.facade, true);
        }
      }
    }
  }

  // Cells to the first building cell along +x, -x, +y, -y (capped at 255),
  // for the analytic shadows.
  void compute_distances() {
    const int nx = c_->nx, ny = c_->ny;
    for (auto& d : c_->dist) d.assign(size_t(nx) * ny, 255);
    auto& px = c_->dist[0];
    auto& mx = c_->dist[1];
    auto& py = c_->dist[2];
    auto& my = c_->dist[3];
    for (int j = 0; j < ny; ++j) {
      int run = 255;
      for (int i = nx - 1; i >= 0; --i) {
        run = c_->occ[cell(i, j)] ? 0 : std::min(255, run + 1);
        px[cell(i, j)] = uint8_t(run);
      }
      run = 255;
      for (int i = 0; i < nx; ++i) {
        run = c_->occ[cell(i, j)] ? 0 : std::min(255, run + 1);
        mx[cell(i, j)] = uint8_t(run);
      }
    }
    for (int i = 0; i < nx; ++i) {
      int run = 255;
      for (int j = ny - 1; j >= 0; --j) {
        run = c_->occ[cell(i, j)] ? 0 : std::min(255, run + 1);
        py[cell(i, j)] = uint8_t(run);
      }
      run = 255;
      for (int j = 0; j < ny; ++j) {
        run = c_->occ[cell(i, j)] ? 0 : std::min(255, run + 1);
        my[cell(i, j)] = uint8_t(run);
      }
    }
  }

  void nearest_lines() {
    auto nearest = [](const std::vector<float>& pos, int n) {
      std::vector<int16_t> out(static_cast<size_t>(n));
      size_t k = 0;
      for (int i = 0; i < n; ++i) {
        const float x = (float(i) + 0.5f) * kCell;
        while (k + 1 < pos.size() && std::fabs(pos[k + 1] - x) < std::fabs(pos[k] - x)) ++k;
        out[size_t(i)] = int16_t(k);
      }
      return out;
    };
    c_->near_v = nearest(c_->vx, c_->nx);
    c_->near_h = nearest(c_->hy, c_->ny);
  }

  bool free_ground(float x, float y, bool sidewalk_only) const {
    const int ix = int(std::floor(x / kCell)), iy = int(std::floor(y / kCell));
    if (ix < 0 || iy < 0 || ix >= c_->nx || iy >= c_->ny) return false;
    if (c_->occ[cell(ix, iy)]) return false;
    const GroundKind k = c_->ground_at(ix, iy);
    return sidewalk_only ? k == GroundKind::Sidewalk : k != GroundKind::Floor;
  }

  uint32_t car_colour() {
    static const uint32_t palette[] = {0xE8E8E6, 0x1A1A1C, 0x9EA2A6, 0x5C6064, 0x1F3358, 0x8C1C1C,
                                       0x24402C, 0xC9BFA8, 0x3C4A6E, 0xD0D4D8, 0x6A2430, 0x2F2F33};
    return palette[rng_.next() % (sizeof(palette) / sizeof(palette[0]))];
  }

  void add_tree(float x, float y, float scale) {  // scale: park trees grow larger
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
  void street_side(bool vertical, float centre, float rhw, float a0, float a1, int side) {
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

  void place_street_objects() {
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

  void place_block_objects() {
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

  void bin_sprites() {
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

  // Glyphs for signs: 3-6 strokes between the nodes of a 3 x 3 lattice, so
  // they look like letters of an unknown script.
  void make_glyphs() {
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
            const float t =
                clampf(((px - ax) * vx + (py - ay) * vy) / (vx * vx + vy * vy), 0.f, 1.f);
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

  void list_streets() {
    const int by = nh_ - 1, bx = nv_ - 1;
    for (int i = 0; i < nv_; ++i)
      for (int j = 0; j < by; ++j)
        if (c_->vseg[size_t(i) * by + j])
          c_->streets.push_back({c_->vx[i], c_->hy[j], c_->vx[i], c_->hy[j + 1], 2.0 * c_->vhw[i],
                                 2.0 * c_->vrhw[i]});
    for (int j = 0; j < nh_; ++j)
      for (int i = 0; i < bx; ++i)
        if (c_->hseg[size_t(j) * bx + i])
          c_->streets.push_back({c_->vx[i], c_->hy[j], c_->vx[i + 1], c_->hy[j], 2.0 * c_->hhw[j],
                                 2.0 * c_->hrhw[j]});
  }

  CityParams p_;
  Rng rng_;
  std::unique_ptr<City::Impl> c_;
  int nv_ = 0, nh_ = 0;
  float density_centre_x_ = 0, density_centre_y_ = 0;
  std::vector<Block> blocks_;
};

void check_params(const CityParams& p) {
  auto bad = [](const std::string& m) { throw StunError("city parameters: " + m); };
  if (!(p.street_width_m >= 6.0 && p.street_width_m <= 40.0))
    bad("street width " + num(p.street_width_m) + " m is outside 6 .. 40 m");
  if (!(p.block_min_m >= p.street_width_m + 16.0))
    bad("block_min " + num(p.block_min_m) + " m must exceed the street width by 16 m");
  if (!(p.block_max_m >= p.block_min_m)) bad("block_max is smaller than block_min");
  // The grids take about 36 bytes per square metre.
  if (!(p.width_m >= 100.0 && p.height_m >= 100.0 && p.width_m <= 6000.0 && p.height_m <= 6000.0 &&
        p.width_m * p.height_m <= 9e6))
    bad("extent " + num(p.width_m) + " x " + num(p.height_m) +
        " m: each side must be 100 .. 6000 m and the area at most 9 km2");
}

}  // namespace

std::shared_ptr<const City> City::generate(const CityParams& p) {
  check_params(p);
  return std::shared_ptr<const City>(new City(Generator(p).run()));
}

City::City(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
City::~City() = default;

const CityParams& City::params() const { return impl_->params; }
const std::vector<StreetSegment>& City::streets() const { return impl_->streets; }

bool City::inside_building(double x, double y) const {
  return impl_->occ_at_m(float(x), float(y)) != 0;
}

bool City::nearest_facade(double x, double y, double heading, double max_dist,
                          FacadeView& out) const {
  const Impl& c = *impl_;
  if (c.occ_at_m(float(x), float(y)) != 0) return false;
  const double dx = std::cos(heading), dy = std::sin(heading);
  bool found = false;
  int nxn = 0, nyn = 0;
  uint32_t id = 0;
  double hit_t = 0;
  walk_grid(c, x, y, dx, dy, max_dist, [&](int ix, int iy, double t, int axis, int step) {
    const uint32_t o = c.occ[size_t(iy) * c.nx + ix];
    if (!o) return true;
    found = true;
    id = o - 1;
    hit_t = t;
    nxn = axis == 0 ? -step : 0;
    nyn = axis == 1 ? -step : 0;
    return false;
  });
  if (!found) return false;
  const double hx = x + hit_t * dx, hy = y + hit_t * dy;
  // Stand 3 m out along the facade normal, closer if the street is narrower.
  double d = 3.0;
  for (double s = 0.25; s <= d + 0.5; s += 0.25) {
    if (c.occ_at_m(float(hx + nxn * s), float(hy + nyn * s)) != 0) {
      d = std::min(d, s - 0.75);
      break;
    }
  }
  if (d < 1.0) return false;
  out.x = hx + nxn * d;
  out.y = hy + nyn * d;
  const int ix = int(std::floor(out.x / kCell)), iy = int(std::floor(out.y / kCell));
  const GroundKind k = c.ground_at(ix, iy);
  if (k != GroundKind::Sidewalk && k != GroundKind::Road && k != GroundKind::Plaza &&
      k != GroundKind::Park)
    return false;
  out.heading = std::atan2(-double(nyn), -double(nxn));
  out.distance = d;
  const Building& b = c.buildings[id];
  const bool front = nxn == b.fnx && nyn == b.fny;
  const bool second = (b.f2nx != 0 || b.f2ny != 0) && nxn == b.f2nx && nyn == b.f2ny;
  out.plain = front ? b.facade.plain : second ? (!b.side_mural && b.facade.plain) : true;
  return true;
}

}  // namespace stun::synth
