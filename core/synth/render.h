#pragma once
// Street-view rendering of the synthetic city: a 2.5D ray caster over
// building footprints with textured facades, billboard objects, ground with
// road, lane markings and sidewalks, and sky.

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "core/synth/city.h"

namespace stun::synth {

struct Camera {
  double x = 0, y = 0;  // metres
  double z = 2.5;       // height above ground
  double heading = 0;   // radians, 0 = +x (east), counter-clockwise
  double pitch = 0;     // radians, > 0 looks up
  double hfov = 1.15;   // horizontal field of view, radians (~66 degrees)
  int width = 128, height = 96;
};

// Scene conditions. Database images use the defaults (clear midday summer).
struct Conditions {
  double sun_elevation = 0.9;       // radians above the horizon (low = long shadows, dusk)
  double sun_azimuth = 2.2;         // radians, same convention as heading
  double light = 1.0;               // overall illumination factor (dusk < 1)
  double colour_temperature = 0.0;  // -1 cold/blue .. 0 neutral .. +1 warm/orange
  double haze = 0.0;                // 0 clear .. 1 dense (distance fog towards the sky colour)
  double season = 0.0;              // 0 summer green .. 0.5 autumn .. 1 bare/winter
  bool shadows = true;
  double clouds = 0.3;  // cloud cover 0 clear .. 1 overcast
};

// An object that is not part of the city: a vehicle or pedestrian in front of
// a query camera (or a vehicle filling the frame).
struct Transient {
  enum class Kind : uint8_t { Car, Van, Bus, Pedestrian } kind = Kind::Car;
  double x = 0, y = 0;         // ground position (metres), centre of the object
  double heading = 0;          // orientation of the object (radians)
  double width = 1.8;          // metres across as seen
  double height = 1.5;         // metres
  uint32_t colour = 0x3060a0;  // 0xRRGGBB body colour
};

struct RenderOutput {
  cv::Mat image;   // CV_8UC3, BGR, camera.height x camera.width
  cv::Mat labels;  // CV_8UC1, PixelLabel per pixel
};

// Renders one view. Deterministic: same inputs, same pixels. Thread-safe
// (the city is read only), so views can be rendered in parallel.
RenderOutput render_view(const City& city, const Camera& cam, const Conditions& cond,
                         const std::vector<Transient>& transients = {});

}  // namespace stun::synth
