#pragma once
// The synthetic city: a grid of streets with some irregularity, lined on both
// sides by buildings with their own facades, plus trees, poles and parked
// vehicles. Everything is procedural and deterministic from the seed.

#include <cstdint>
#include <memory>
#include <vector>

namespace stun::synth {

struct CityParams {
  uint64_t seed = 1;
  double width_m = 900.0;                         // extent along x (east)
  double height_m = 500.0;                        // extent along y (north)
  double block_min_m = 55.0, block_max_m = 85.0;  // street spacing (jittered)
  double street_width_m = 14.0;                   // kerb to kerb plus sidewalks
};

// A straight street segment between two intersections. Cameras stand on it.
struct StreetSegment {
  double x0, y0, x1, y1;  // centreline end points (metres)
  double width;           // building line to building line
  // Kerb to kerb. Parked cars stand in its outer 2.1 m on both sides, so a
  // camera further than road_width / 2 - 2.2 m from the centre line may
  // stand inside one.
  double road_width = 0;
};

// What a pixel shows; the renderer's label image holds these values.
enum class PixelLabel : uint8_t {
  Sky = 0,
  Ground = 1,
  PlainWall = 2,          // facade without distinctive detail (bare wall, side wall)
  DistinctiveFacade = 3,  // windows, doors, shop fronts, signs, cornices, murals, landmarks
  StaticObject = 4,       // trees, poles, parked vehicles
  Transient = 5,          // vehicles and pedestrians added to a query
};

// A building face close to a point: where a camera must stand to face it.
struct FacadeView {
  double x, y;      // a point on the sidewalk in front of the facade
  double heading;   // radians, camera heading that looks straight at it
  double distance;  // metres from (x, y) to the facade
  bool plain;       // the facade has little distinctive detail
};

class City {
 public:
  static std::shared_ptr<const City> generate(const CityParams& p);
  ~City();

  const CityParams& params() const;
  const std::vector<StreetSegment>& streets() const;

  // The facade nearest to (x, y) on the side a heading points to (within
  // max_dist metres); false when there is none.
  bool nearest_facade(double x, double y, double heading, double max_dist, FacadeView& out) const;

  // True when (x, y) lies inside a building footprint (cameras and objects
  // must not stand there).
  bool inside_building(double x, double y) const;

  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  explicit City(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace stun::synth
