#pragma once
// Test fixture: a run file on the tiny synthetic city from the raw-pixel
// baseline, with made-up variances (until trained models exist):
//   "pixel16-hs"  grey 16x16 thumbnails, sigma^2 = 1 - HS of the query image
//                 (low-contrast images are the uncertain ones, as in the paper)
//   "pixel8-tex"  grey 8x8 thumbnails, sigma^2 = 1 / (1 + 50 var(thumbnail))
//   "pixel16"     the 16x16 thumbnails without a variance (Ds = 0)

#include <filesystem>
#include <string>
#include <vector>

#include "core/io/run_file.h"
#include "tests/support/tiny_city.h"

namespace stun::testing {

// The run of the three methods above (those named in `methods`, all when
// empty) on the city's test split, image roots set to the city's folders,
// with a short made-up training record "pixel16-hs" when `with_training`.
RunFile make_city_run(const std::filesystem::path& city_dir,
                      const std::vector<std::string>& methods = {}, bool with_training = true);

}  // namespace stun::testing
