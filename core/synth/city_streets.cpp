// The synthetic city, part 2 of 5 (city_detail.h): the streets: their centre
// lines, the blocks between them (some merged, some parks and plazas), the
// ground they pave, the nearest line to each grid row and column, the list of
// street segments.

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "core/synth/city_detail.h"

namespace stun::synth::procgen::city_detail {
namespace {

constexpr float kBand = 24.f;  // depth of the building band outside the outermost streets

}  // namespace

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

Block Generator::interior_block(int bi, int bj) const {
  return {c_->vx[bi] + c_->vhw[bi], c_->hy[bj] + c_->hhw[bj], c_->vx[bi + 1] - c_->vhw[bi + 1],
          c_->hy[bj + 1] - c_->hhw[bj + 1], BlockKind::Buildings};
}

// Interior blocks, some merged into one by removing the street piece
// between them (the street stops at a T junction), some left open as
// parks and plazas; and the band of buildings around the outer streets.
void Generator::make_blocks() {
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
        b = {std::min(b.x0, o.x0), std::min(b.y0, o.y0), std::max(b.x1, o.x1), std::max(b.y1, o.y1),
             BlockKind::Buildings};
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
  auto intervals = [](const std::vector<float>& pos, const std::vector<float>& hw, double extent) {
    std::vector<std::pair<float, float>> out;
    out.emplace_back(0.f, pos[0] - hw[0]);
    for (size_t i = 0; i < pos.size(); ++i) {
      out.emplace_back(pos[i] - hw[i], pos[i] + hw[i]);
      if (i + 1 < pos.size()) out.emplace_back(pos[i] + hw[i], pos[i + 1] - hw[i + 1]);
    }
    out.emplace_back(pos.back() + hw.back(), float(extent));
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

void Generator::raster_streets() {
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

void Generator::nearest_lines() {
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

void Generator::list_streets() {
  const int by = nh_ - 1, bx = nv_ - 1;
  for (int i = 0; i < nv_; ++i)
    for (int j = 0; j < by; ++j)
      if (c_->vseg[size_t(i) * by + j])
        c_->streets.push_back(
            {c_->vx[i], c_->hy[j], c_->vx[i], c_->hy[j + 1], 2.0 * c_->vhw[i], 2.0 * c_->vrhw[i]});
  for (int j = 0; j < nh_; ++j)
    for (int i = 0; i < bx; ++i)
      if (c_->hseg[size_t(j) * bx + i])
        c_->streets.push_back(
            {c_->vx[i], c_->hy[j], c_->vx[i + 1], c_->hy[j], 2.0 * c_->hhw[j], 2.0 * c_->hrhw[j]});
}

}  // namespace stun::synth::procgen::city_detail
