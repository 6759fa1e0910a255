#pragma once
// Internal to the facade code, which is three files: facade.cpp picks a
// building's facade (generation), facade_ground.cpp shades its ground floor
// (shops, entrances, garages), facade_shade.cpp the rest of a facade column
// and every pixel of it. What more than one of them uses is here.

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "core/synth/facade.h"

namespace stun::synth::procgen::facade_detail {

// Fraction of [a, b] covered by the bands [k P, k P + m), k integer: a box
// filtered periodic line pattern.
inline float band_cover(float a, float b, float P, float m) {
  auto F = [&](float x) {
    const float q = std::floor(x / P);
    return q * m + std::min(x - q * P, m);
  };
  return b > a ? clampf((F(b) - F(a)) / (b - a), 0.f, 1.f) : 0.f;
}

inline Rgb hsv(float h, float s, float v) {
  h = fracf(h) * 6.f;
  const int i = int(h);
  const float f = h - float(i);
  const float p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  switch (i) {
    case 0:
      return {v, t, p};
    case 1:
      return {q, v, p};
    case 2:
      return {p, v, t};
    case 3:
      return {p, q, v};
    case 4:
      return {t, p, v};
    default:
      return {v, p, q};
  }
}

// A saturated colour for signs, awnings and murals, from a hash.
inline Rgb vivid(uint32_t h) {
  const float hue = unit(h);
  const float s = 0.65f + 0.35f * unit(hash32(h + 1));
  const float v = 0.55f + 0.4f * unit(hash32(h + 2));
  return hsv(hue, s, v);
}

// The ground floor of a facade column: set-up (per column) and shading (per
// pixel below the ground floor's height), facade_ground.cpp.
void ground_column(const Facade& f, float u, float L, FacadeColumn& c);
void ground_floor(const City::Impl& city, FacadeColumn& c, float z, FacadeShade& s,
                  const Rgb& wall);

// A window pane at (wx, wy) in [0, 1]^2 of its opening, facade_shade.cpp.
void pane(const Facade& f, uint32_t h, float wx, float wy, FacadeShade& s);

}  // namespace stun::synth::procgen::facade_detail
