#pragma once
// The database side: hubness, the distribution of how many queries' top-1
// each database image is. A few images that many queries retrieve (hubs)
// are where a ranking's errors concentrate.

#include <QString>

#include <cstdint>
#include <memory>
#include <vector>

#include "ui/charts/figure.h"

namespace stun::ui {

// Figure "hubness_<method>" holding chart "hubness": one bar set "database
// images" with histogram[c] database images over category c (the top-1
// count, 0 .. max), and the most-retrieved count named in the title.
std::unique_ptr<Figure> make_hubness_figure(const QString& method,
                                            const std::vector<int64_t>& histogram);

}  // namespace stun::ui
