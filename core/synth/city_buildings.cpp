// The synthetic city, part 3 of 5 (city_detail.h): the buildings lining the
// blocks (frontages, depths, corners, roofs, facades) and each open cell's
// distance to the first building cell.

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "core/synth/city_detail.h"
#include "core/synth/facade.h"

namespace stun::synth::procgen::city_detail {

float Generator::density(float x, float y) const {
  const float dx = x - density_centre_x_, dy = y - density_centre_y_;
  const float sigma = 0.33f * float(std::max(p_.width_m, p_.height_m));
  const float d = std::exp(-(dx * dx + dy * dy) / (2.f * sigma * sigma));
  const float n = value_noise(x / 180.f, y / 180.f, uint32_t(p_.seed) ^ 0xD3u);
  return clampf(0.1f + 0.8f * d + 0.3f * (n - 0.5f), 0.f, 1.f);
}

bool Generator::faces_street(float x, float y) const {
  const int ix = int(std::floor(x / kCell)), iy = int(std::floor(y / kCell));
  const GroundKind k = c_->ground_at(ix, iy);
  return k == GroundKind::Sidewalk || k == GroundKind::Road;
}

int Generator::add_building(float x0, float y0, float x1, float y1, int nx, int ny,
                            float frontage) {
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
std::vector<std::pair<float, float>> Generator::frontages(float a0, float a1) {
  std::vector<std::pair<float, float>> out;
  float a = a0;
  while (a1 - a >= 3.9f) {
    const float rem = a1 - a;
    float w = snap(6.0 + 19.0 * std::pow(rng_.uniform(), 1.6));
    if (rem - w < 6.f) w = rem <= 26.f ? rem : snap(0.5 * rem);
    out.emplace_back(a, a + w);
    a += w;
    if (a1 - a > 14.f && rng_.chance(0.06)) a += snap(rng_.uniform(2.0, 4.5));
  }
  if (!out.empty() && out.back().second == a && a < a1) out.back().second = a1;
  return out;
}

// Lines the street sides of a block with buildings fronting the sidewalk.
void Generator::line_block(const Block& b) {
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
    for (const auto& corners : cid) {
      const int id = corners[end];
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
void Generator::compute_distances() {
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

}  // namespace stun::synth::procgen::city_detail
