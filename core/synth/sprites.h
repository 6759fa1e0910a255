#pragma once
// Billboard objects: trees, street lights, vehicles, pedestrians, statues and
// benches, shaded per pixel from their local coordinates.

#include "core/synth/city_impl.h"

namespace stun::synth::procgen {

enum class Shape : uint8_t { Tree, StreetLight, Car, Van, Bus, Pedestrian, Statue, Bench };

// One object as seen from the camera, ready to shade.
struct SpriteView {
  Shape shape;
  float w, h;        // apparent width and height (metres)
  float side;        // vehicles: |sin| of the angle between heading and view (1 = side view)
  bool away;         // vehicles: we see its back
  float front_sign;  // vehicles in side view: +1 when the front is to the right
  float arm;         // street lights: arm length towards screen right (negative: left)
  float season;      // trees: 0 summer .. 0.5 autumn .. 1 bare
  uint32_t seed;
  Rgb colour;
};

struct SpriteShade {
  Rgb albedo;
  Rgb emit;
};

// Shades the point xm metres right of the object's centre line and zm metres
// above the ground; false where the object does not cover the point.
bool shade_sprite(const SpriteView& s, float xm, float zm, float px, SpriteShade& out);

}  // namespace stun::synth::procgen
