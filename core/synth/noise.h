#pragma once
// Deterministic randomness for the synthetic city: a splitmix64 generator for
// generation-time choices and integer hashes / value noise for per-pixel
// texture. Nothing here depends on the standard library's distributions, so
// the same seed gives the same city on every platform.

#include <cmath>
#include <cstdint>

namespace stun::synth::procgen {

inline uint64_t splitmix64(uint64_t& state) {
  uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// Combines two values into a well mixed 64-bit seed.
inline uint64_t mix_seed(uint64_t a, uint64_t b) {
  uint64_t s = a ^ (b * 0xD1B54A32D192ED03ull + 0x8CB92BA72F3D8DD7ull);
  return splitmix64(s);
}

// Generation-time random numbers.
class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  uint64_t next() { return splitmix64(state_); }
  // Uniform in [0, 1).
  double uniform() { return double(next() >> 11) * (1.0 / 9007199254740992.0); }
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  // Uniform integer in [lo, hi].
  int range(int lo, int hi) { return lo + int(next() % uint64_t(hi - lo + 1)); }
  bool chance(double p) { return uniform() < p; }

 private:
  uint64_t state_;
};

// 32-bit integer hashes for per-pixel texture.
inline uint32_t hash32(uint32_t x) {
  x ^= x >> 16;
  x *= 0x7FEB352Du;
  x ^= x >> 15;
  x *= 0x846CA68Bu;
  x ^= x >> 16;
  return x;
}
inline uint32_t hash2(int32_t x, int32_t y, uint32_t seed) {
  return hash32(uint32_t(x) * 0x8DA6B343u ^ hash32(uint32_t(y) * 0xD8163841u ^ seed));
}
inline uint32_t hash3(int32_t x, int32_t y, int32_t z, uint32_t seed) {
  return hash2(x, y, hash32(uint32_t(z) * 0xCB1AB31Fu ^ seed));
}
// A hash as a float in [0, 1).
inline float unit(uint32_t h) { return float(h >> 8) * (1.0f / 16777216.0f); }

inline float lerpf(float a, float b, float t) { return a + (b - a) * t; }
inline float clampf(float v, float lo, float hi) { return v < lo ? lo : (v > hi ? hi : v); }
inline float fracf(float x) { return x - std::floor(x); }
inline float smoothstepf(float e0, float e1, float x) {
  const float t = clampf((x - e0) / (e1 - e0), 0.f, 1.f);
  return t * t * (3.f - 2.f * t);
}

// Smooth value noise in [0, 1] with unit lattice spacing.
inline float value_noise(float x, float y, uint32_t seed) {
  const float fx = std::floor(x), fy = std::floor(y);
  const int ix = int(fx), iy = int(fy);
  float tx = x - fx, ty = y - fy;
  tx = tx * tx * (3.f - 2.f * tx);
  ty = ty * ty * (3.f - 2.f * ty);
  const float a = unit(hash2(ix, iy, seed)), b = unit(hash2(ix + 1, iy, seed));
  const float c = unit(hash2(ix, iy + 1, seed)), d = unit(hash2(ix + 1, iy + 1, seed));
  return lerpf(lerpf(a, b, tx), lerpf(c, d, tx), ty);
}

// Three octaves of value noise, in [0, 1].
inline float fbm3(float x, float y, uint32_t seed) {
  return 0.5714f * value_noise(x, y, seed) +
         0.2857f * value_noise(x * 2.03f, y * 2.03f, seed + 17) +
         0.1429f * value_noise(x * 4.11f, y * 4.11f, seed + 41);
}

// Colour in linear-ish [0, 1] RGB.
struct Rgb {
  float r = 0, g = 0, b = 0;
};
inline Rgb operator+(Rgb a, Rgb b) { return {a.r + b.r, a.g + b.g, a.b + b.b}; }
inline Rgb operator-(Rgb a, Rgb b) { return {a.r - b.r, a.g - b.g, a.b - b.b}; }
inline Rgb operator*(Rgb a, float s) { return {a.r * s, a.g * s, a.b * s}; }
inline Rgb operator*(Rgb a, Rgb b) { return {a.r * b.r, a.g * b.g, a.b * b.b}; }
inline Rgb mix(Rgb a, Rgb b, float t) { return a + (b - a) * t; }
inline Rgb rgb_hex(uint32_t c) {
  return {float((c >> 16) & 255) / 255.f, float((c >> 8) & 255) / 255.f, float(c & 255) / 255.f};
}
inline float luma(Rgb c) { return 0.299f * c.r + 0.587f * c.g + 0.114f * c.b; }

}  // namespace stun::synth::procgen
