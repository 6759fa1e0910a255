#include "core/synth/sprites.h"

#include <algorithm>
#include <cmath>

namespace stun::synth::procgen {
namespace {

bool tree(const SpriteView& s, float xm, float zm, float px, SpriteShade& o) {
  const float h = s.h, w = s.w;
  const float crown_bottom = std::max(2.2f, h * 0.3f);
  const float rz = 0.5f * (h - crown_bottom), rx = 0.5f * w;
  const float cz = crown_bottom + rz;
  const float trunk_w = 0.1f + 0.012f * h;
  const Rgb bark = Rgb{0.30f, 0.24f, 0.18f} * (0.8f + 0.3f * unit(s.seed));
  const float dx = xm / rx, dz = (zm - cz) / rz;
  const float r2 = dx * dx + dz * dz;
  const uint32_t seed = s.seed;
  if (r2 < 1.25f) {
    const float edge = value_noise(xm * 1.1f + 10.f, zm * 1.1f, seed);
    if (r2 < 0.62f + 0.5f * edge) {
      // Leaf cover falls from full (autumn) to bare twigs (winter).
      const float season = s.season;
      const float cover = season <= 0.5f ? 1.f : 1.f - 1.7f * (season - 0.5f);
      const float clump = value_noise(xm * 2.2f, zm * 2.2f, seed + 3);
      const float detail = px < 0.12f ? value_noise(xm * 7.f, zm * 7.f, seed + 11) : 0.5f;
      const bool leaf = cover >= 1.f || clump * 0.7f + detail * 0.3f < cover;
      if (leaf) {
        const float hue = unit(hash32(seed));
        const Rgb summer = mix(Rgb{0.16f, 0.30f, 0.09f}, Rgb{0.30f, 0.44f, 0.14f}, hue);
        const Rgb autumn_set[4] = {{0.78f, 0.42f, 0.10f},
                                   {0.70f, 0.22f, 0.08f},
                                   {0.85f, 0.66f, 0.16f},
                                   {0.55f, 0.48f, 0.14f}};
        const Rgb autumn = autumn_set[hash32(seed + 9) % 4];
        const Rgb winter = {0.36f, 0.30f, 0.24f};
        const Rgb base = season <= 0.5f ? mix(summer, autumn, season * 2.f)
                                        : mix(autumn, winter, std::min(1.f, (season - 0.5f) * 2.f));
        const float light = 0.6f + 0.55f * clump + 0.18f * dz - 0.1f * dx * dx;
        o.albedo = base * (light * (0.9f + 0.2f * detail));
        o.emit = {0, 0, 0};
        return true;
      }
      // Bare crown: thin twigs.
      const float twig = value_noise(xm * 6.f, zm * 6.f, seed + 5);
      if (std::fabs(twig - 0.5f) < 0.04f + 0.04f * std::min(1.f, px * 4.f)) {
        o.albedo = bark * 0.9f;
        o.emit = {0, 0, 0};
        return true;
      }
    }
  }
  if (std::fabs(xm) < trunk_w && zm < cz) {
    o.albedo = bark * (0.85f + 0.3f * (xm / trunk_w + 1.f) * 0.5f);
    o.emit = {0, 0, 0};
    return true;
  }
  // Main branches of a bare tree.
  if (s.season > 0.6f && zm > crown_bottom && zm < cz + 0.6f * rz) {
    const float t = (zm - crown_bottom) / (0.6f * rz + cz - crown_bottom);
    for (float dir : {-1.f, 1.f}) {
      const float bx = dir * t * rx * 0.55f;
      if (std::fabs(xm - bx) < trunk_w * (1.f - 0.6f * t)) {
        o.albedo = bark;
        o.emit = {0, 0, 0};
        return true;
      }
    }
  }
  return false;
}

bool street_light(const SpriteView& s, float xm, float zm, SpriteShade& o) {
  const Rgb metal = s.colour;
  const float h = s.h;
  o.emit = {0, 0, 0};
  if (std::fabs(xm) < 0.09f && zm < h - 0.05f) {
    o.albedo = metal * (zm < 1.2f ? 0.8f : 1.f);
    if (zm < 0.5f && std::fabs(xm) < 0.13f) o.albedo = metal * 0.7f;
    return true;
  }
  if (std::fabs(xm) < 0.13f && zm < 0.5f) {
    o.albedo = metal * 0.7f;
    return true;
  }
  const float arm = s.arm;
  const float lo = std::min(0.f, arm), hi = std::max(0.f, arm);
  if (xm >= lo && xm <= hi && zm > h - 0.2f && zm < h - 0.08f) {
    o.albedo = metal;
    return true;
  }
  const float head = std::fabs(arm) < 0.15f ? 0.2f : 0.32f;
  if (std::fabs(xm - arm) < head && zm > h - 0.38f && zm < h - 0.1f) {
    if (zm < h - 0.3f) {
      o.albedo = {0.9f, 0.88f, 0.8f};
      o.emit = Rgb{1.0f, 0.85f, 0.55f} * 1.2f;
    } else {
      o.albedo = metal * 0.8f;
    }
    return true;
  }
  return false;
}

// A vehicle's pixel above the underbody: where it is (xn = xm / hw in
// -1 .. 1, ax = |xn|) and what its parts share.
struct VehiclePoint {
  float xm, zm;
  float hw, xn, ax;
  float side, h, wheel_r;
  float body_top, body_bottom;
  bool bus, van;
  Rgb body, glass;
};

// A vehicle's body (below body_top): rounded corners, bumper, lights and
// plate (front or back) or doors, crease and wheel arches (side), a bus's
// window band. False where a rounded corner cuts it away.
inline bool vehicle_body(const SpriteView& s, const VehiclePoint& p, SpriteShade& o) {
  const float xm = p.xm, zm = p.zm, hw = p.hw, xn = p.xn, ax = p.ax;
  const float side = p.side, h = p.h, wheel_r = p.wheel_r;
  const float body_top = p.body_top, body_bottom = p.body_bottom;
  const bool bus = p.bus, van = p.van;
  const Rgb body = p.body, glass = p.glass;
  // Rounded corners.
  const float corner = bus ? 0.12f : 0.18f;
  if (ax * hw > hw - corner && (zm > body_top - corner || zm < body_bottom + 0.05f)) {
    const float cx = hw - corner,
                cz = zm > body_top - corner ? body_top - corner : body_bottom + corner;
    const float dx = ax * hw - cx, dz = zm - cz;
    if (dx * dx + dz * dz > corner * corner) return false;
  }
  const float t = (zm - body_bottom) / (body_top - body_bottom);
  Rgb c = body * (0.82f + 0.25f * t);
  if (std::fabs(t - 0.72f) < 0.05f) c = body * 1.15f;  // shoulder highlight
  if (zm < body_bottom + 0.12f) c = bus ? body * 0.6f : Rgb{0.12f, 0.12f, 0.13f};  // bumper / skirt
  if (side < 0.5f) {
    // Front or back: lights and plate.
    if (ax > 0.62f && ax < 0.9f && t > 0.45f && t < 0.7f) {
      if (s.away) {
        c = {0.70f, 0.06f, 0.05f};
        o.emit = Rgb{0.9f, 0.1f, 0.05f} * 0.4f;
      } else {
        c = {0.88f, 0.88f, 0.82f};
        o.emit = Rgb{1.0f, 0.95f, 0.8f} * 0.5f;
      }
    }
    if (ax < 0.22f && t > 0.12f && t < 0.32f) c = {0.9f, 0.9f, 0.86f};
  } else {
    const float fx = xn * s.front_sign;  // +1 at the front
    const float seam = 0.012f + 0.02f / std::max(hw, 0.5f);
    if (!bus && !van && (std::fabs(fx - 0.12f) < seam || std::fabs(fx + 0.38f) < seam) && t > 0.15f)
      c = body * 0.6f;                                                     // door gaps
    if (van && std::fabs(fx + 0.05f) < seam && t > 0.1f) c = body * 0.6f;  // sliding door
    if (std::fabs(t - 0.5f) < 0.025f) c = c * 0.85f;                       // crease
    // Wheel arches: a dark rim around each wheel.
    const float wc = bus ? 0.68f : 0.64f;
    for (float sgn : {-1.f, 1.f}) {
      const float wx = (xn - sgn * wc) * hw, wz = zm - wheel_r;
      const float d = std::sqrt(wx * wx + wz * wz);
      if (d < wheel_r * 1.22f) c = Rgb{0.06f, 0.06f, 0.065f};
    }
  }
  if (bus && zm > h * 0.38f && zm < h * 0.85f) {
    // Window band with pillars.
    if (side > 0.5f) {
      if (std::fabs(std::fmod(xm + 30.f, 1.3f) - 0.65f) > 0.07f && ax < 0.95f) c = glass;
    } else if (ax < 0.88f) {
      c = mix(glass, Rgb{0.45f, 0.5f, 0.56f}, 0.3f * (zm - h * 0.38f) / (h * 0.47f));
    }
  }
  if (van && zm > h * 0.5f * 0.9f) c = body;  // the box continues above
  o.albedo = c;
  return true;
}

// Above a car's or van's body: the cabin with its windows (car) or the box
// (van). False above the roof or beside the cabin.
inline bool vehicle_top(const SpriteView& s, const VehiclePoint& p, SpriteShade& o) {
  const float zm = p.zm, hw = p.hw, xn = p.xn, ax = p.ax;
  const float side = p.side, h = p.h;
  const float body_top = p.body_top;
  const bool van = p.van;
  const Rgb body = p.body, glass = p.glass;
  const float t = (zm - body_top) / (h - body_top);
  if (t > 1.f) return false;
  if (van) {
    const float half = lerpf(0.9f, 0.97f, side) - 0.05f * t;
    if (ax > half) return false;
    Rgb c = body * (0.95f + 0.1f * t);
    if (side > 0.5f) {
      const float front = xn * s.front_sign;  // +1 at the front
      if (front > 0.55f && front < half - 0.04f && t < 0.85f) c = glass;
    } else if (t > 0.1f && t < 0.8f && ax < half - 0.1f && !s.away) {
      c = glass;
    } else if (s.away && std::fabs(xn) < 0.02f) {
      c = body * 0.6f;  // rear door split
    }
    o.albedo = c;
    return true;
  }
  const float bottom_half = lerpf(0.88f, 0.6f, side), top_half = lerpf(0.72f, 0.36f, side);
  const float half = lerpf(bottom_half, top_half, t);
  const float shift = side * 0.08f * -s.front_sign;  // cabin sits slightly back
  const float xc = xn - shift;
  if (std::fabs(xc) > half) return false;
  const float inset = 0.06f / hw;
  Rgb c = body;
  if (t > 0.12f && t < 0.86f && std::fabs(xc) < half - inset) {
    c = mix(glass, Rgb{0.50f, 0.56f, 0.62f}, 0.35f * t);
    if (side > 0.5f && std::fabs(xc) < 0.03f) c = body * 0.7f;  // pillar
  } else if (t >= 0.86f) {
    c = body * 1.08f;
  }
  o.albedo = c;
  return true;
}

// Cars, vans and buses, shaded in coordinates normalised to the half width.
bool vehicle(const SpriteView& s, float xm, float zm, SpriteShade& o) {
  const float hw = 0.5f * s.w;
  const float xn = xm / hw;  // -1 .. 1
  const float ax = std::fabs(xn);
  const float side = s.side;
  const Rgb body = s.colour;
  const Rgb glass = {0.10f, 0.13f, 0.17f};
  const Rgb tyre = {0.05f, 0.05f, 0.055f};
  o.emit = {0, 0, 0};
  const bool bus = s.shape == Shape::Bus, van = s.shape == Shape::Van;
  const float h = s.h;
  const float wheel_r = bus ? 0.5f : 0.33f;
  // Wheels.
  if (side > 0.5f) {
    const float wc = bus ? 0.68f : 0.64f;
    for (float sgn : {-1.f, 1.f}) {
      const float wx = (xn - sgn * wc) * hw, wz = zm - wheel_r;
      const float d2 = wx * wx + wz * wz;
      if (d2 < wheel_r * wheel_r) {
        o.albedo = d2 < 0.25f * wheel_r * wheel_r ? Rgb{0.45f, 0.46f, 0.48f} : tyre;
        return true;
      }
    }
  } else if (zm < wheel_r * 1.05f && ax > 0.62f && ax < 0.96f) {
    o.albedo = tyre;
    return true;
  }
  if (ax > 1.f) return false;
  const float body_top = bus ? h * 0.96f : van ? h * 0.5f : h * 0.58f;
  const float body_bottom = bus ? 0.35f : 0.3f;
  if (zm < body_bottom) {
    if (ax < 0.92f) {
      o.albedo = {0.04f, 0.04f, 0.045f};  // under the body
      return true;
    }
    return false;
  }
  const VehiclePoint p{xm,      zm,       hw,          xn,  ax,  side, h,
                       wheel_r, body_top, body_bottom, bus, van, body, glass};
  if (zm < body_top) return vehicle_body(s, p, o);
  if (bus) return false;
  // Cabin (car) or box (van).
  return vehicle_top(s, p, o);
}

bool pedestrian(const SpriteView& s, float xm, float zm, SpriteShade& o) {
  const float h = s.h;
  const float k = h / 1.75f;
  const uint32_t hs = s.seed;
  const Rgb skin_set[4] = {
      {0.86f, 0.66f, 0.52f}, {0.62f, 0.44f, 0.32f}, {0.42f, 0.28f, 0.2f}, {0.78f, 0.58f, 0.44f}};
  const Rgb skin = skin_set[hs % 4];
  const Rgb hair = (hs >> 3) & 1 ? Rgb{0.12f, 0.09f, 0.07f} : Rgb{0.45f, 0.32f, 0.2f};
  const Rgb legs = (hs >> 5) & 1 ? Rgb{0.12f, 0.14f, 0.22f} : Rgb{0.25f, 0.24f, 0.22f};
  o.emit = {0, 0, 0};
  const float head_z = h - 0.12f * k, head_r = 0.11f * k;
  const float dx = xm, dz = zm - head_z;
  if (dx * dx + dz * dz < head_r * head_r) {
    o.albedo = dz > head_r * 0.35f ? hair : skin;
    return true;
  }
  if (std::fabs(xm) < 0.05f * k && zm > h - 0.28f * k && zm <= head_z) {
    o.albedo = skin;
    return true;
  }
  const float shoulder = h - 0.27f * k, hip = 0.86f * k;
  if (zm > hip && zm < shoulder) {
    const float t = (zm - hip) / (shoulder - hip);
    const float half = (0.15f + 0.06f * t) * k;
    if (std::fabs(xm) < half) {
      o.albedo = s.colour * (0.85f + 0.2f * t);
      return true;
    }
    if (std::fabs(xm) < half + 0.07f * k && zm > hip - 0.05f * k) {  // arms
      o.albedo = zm < hip + 0.12f * k ? skin : s.colour * 0.8f;
      return true;
    }
  }
  if (zm <= hip + 0.02f) {
    const float t = zm / hip;
    const float spread = 0.05f * k + 0.04f * k * (1.f - t);
    const float lw = 0.065f * k;
    if (std::fabs(std::fabs(xm) - spread) < lw) {
      o.albedo = zm < 0.08f * k ? Rgb{0.08f, 0.08f, 0.08f} : legs;
      return true;
    }
  }
  return false;
}

bool statue(const SpriteView& s, float xm, float zm, SpriteShade& o) {
  const float h = s.h, w = s.w;
  const float plinth = 0.32f * h;
  o.emit = {0, 0, 0};
  const Rgb stone = {0.70f, 0.67f, 0.61f};
  if (zm < plinth) {
    const float half = zm > plinth - 0.2f ? 0.5f * w : 0.44f * w;
    if (std::fabs(xm) < half) {
      o.albedo = stone * (zm > plinth - 0.2f ? 1.05f : 0.9f);
      return true;
    }
    return false;
  }
  const float fig = h - plinth;
  const float t = (zm - plinth) / fig;
  const Rgb bronze = s.colour;
  float half = 0.f;
  if (t < 0.78f)
    half = (0.2f - 0.06f * t) * w;  // body / robe
  else if (t < 0.82f)
    half = 0.06f * w;  // neck
  else if (t < 0.98f)
    half = 0.09f * w * std::sqrt(std::max(0.f, 1.f - std::pow((t - 0.9f) / 0.08f, 2.f)));  // head
  if (std::fabs(xm) < half) {
    o.albedo = bronze * (0.8f + 0.4f * t);
    return true;
  }
  // A raised arm.
  if (t > 0.55f && t < 0.98f && xm > 0.1f * w && xm < 0.18f * w) {
    o.albedo = bronze;
    return true;
  }
  return false;
}

bool bench(const SpriteView& s, float xm, float zm, SpriteShade& o) {
  const float hw = 0.5f * s.w;
  o.emit = {0, 0, 0};
  if (std::fabs(xm) > hw) return false;
  const Rgb wood = s.colour;
  const Rgb iron = {0.1f, 0.1f, 0.1f};
  if (zm > 0.4f && zm < 0.47f) {
    o.albedo = wood;
    return true;
  }
  if (zm > 0.55f && zm < 0.85f && std::fmod(zm - 0.55f, 0.1f) < 0.065f) {
    o.albedo = wood * 0.9f;
    return true;
  }
  if (zm < 0.85f && std::fabs(std::fabs(xm) - (hw - 0.12f)) < 0.05f) {
    o.albedo = iron;
    return true;
  }
  return false;
}

}  // namespace

bool shade_sprite(const SpriteView& s, float xm, float zm, float px, SpriteShade& out) {
  switch (s.shape) {
    case Shape::Tree:
      return tree(s, xm, zm, px, out);
    case Shape::StreetLight:
      return street_light(s, xm, zm, out);
    case Shape::Car:
    case Shape::Van:
    case Shape::Bus:
      return vehicle(s, xm, zm, out);
    case Shape::Pedestrian:
      return pedestrian(s, xm, zm, out);
    case Shape::Statue:
      return statue(s, xm, zm, out);
    case Shape::Bench:
      return bench(s, xm, zm, out);
  }
  return false;
}

}  // namespace stun::synth::procgen
