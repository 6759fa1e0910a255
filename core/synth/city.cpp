// The synthetic city, part 1 of 5 (city_detail.h): the order of generation
// (Generator::run) and the public City queries.

#include "core/synth/city.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "core/synth/city_detail.h"
#include "core/synth/city_impl.h"
#include "core/util/error.h"

namespace stun::synth {
namespace {

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

}  // namespace
}  // namespace stun::synth

namespace stun::synth::procgen::city_detail {

std::unique_ptr<City::Impl> Generator::run() {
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

}  // namespace stun::synth::procgen::city_detail

namespace stun::synth {
using namespace procgen;
using namespace procgen::city_detail;
namespace {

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
