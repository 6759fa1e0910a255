#pragma once
// The nuisance scatter: one method's per-query uncertainty against one
// number attribute of the queries (the synthetic city's nuisance ground
// truth, MSLS's night), with the binned mean and Spearman's rho. The
// paper's fourth claim, that STUN's uncertainty follows what makes a query
// hard, made visible per attribute.

#include <memory>

#include "core/io/place_dataset.h"
#include "ui/charts/figure.h"
#include "ui/charts/method_data.h"

namespace stun::ui {

// Figure "attribute_<method>_<attribute>" holding chart "attribute_scatter":
// scatter series "correct" and "wrong" (attribute, uncertainty) per
// evaluated query with a known value, line series "binned mean" in the
// method's colour; the title states rho and the number of queries. Throws
// StunError for a method without uncertainty or a text attribute.
std::unique_ptr<Figure> make_attribute_figure(const MethodData& method, const Attribute& attribute);

}  // namespace stun::ui
