// The synthetic city's renderer: milliseconds per image at 128 x 96 and
// 640 x 480 on one thread, on the default city. Prints its figures; with
// STUN_SYNTH_SAMPLES=DIR it also writes DIR/synth_sample.png.

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "core/synth/city.h"
#include "core/synth/render.h"

using namespace stun::synth;

namespace {

double heading_of(const StreetSegment& s) { return std::atan2(s.y1 - s.y0, s.x1 - s.x0); }

// A camera on a street's centre line, `frac` along it, looking along it.
Camera along(const StreetSegment& s, double frac, int w, int h) {
  Camera c;
  c.x = s.x0 + frac * (s.x1 - s.x0);
  c.y = s.y0 + frac * (s.y1 - s.y0);
  c.heading = heading_of(s);
  c.width = w;
  c.height = h;
  return c;
}

}  // namespace

int main() {
  const auto city = City::generate(CityParams{});
  const auto& streets = city->streets();
  for (int size : {128, 640}) {
    const int n = size == 128 ? 300 : 12;
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < n; ++i) {
      Camera cam = along(streets[size_t(i * 7) % streets.size()], 0.4, size, size * 3 / 4);
      cam.heading += 0.5236 * (i % 12);
      render_view(*city, cam, Conditions{});
    }
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() /
        n;
    std::printf("render %dx%d: %.2f ms per image (one thread)\n", size, size * 3 / 4, ms);
  }
  if (const char* dir = std::getenv("STUN_SYNTH_SAMPLES")) {
    cv::imwrite(std::string(dir) + "/synth_sample.png",
                render_view(*city, along(streets[5], 0.5, 640, 480), Conditions{}).image);
  }
  return 0;
}
