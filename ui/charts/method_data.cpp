#include "ui/charts/method_data.h"

#include "ui/charts/style.h"

namespace stun::ui {

std::vector<MethodData> method_data(const RunFile& run, const EvaluatedRun& evaluated) {
  std::vector<MethodData> out;
  for (const auto& [name, eval] : evaluated.methods) {
    MethodData m;
    m.name = QString::fromStdString(name);
    m.label = shown_text(name);
    m.eval = &eval;
    int index = int(out.size());
    for (size_t i = 0; i < run.methods.size(); ++i) {
      if (run.methods[i].name == name) {
        m.record = &run.methods[i];
        index = int(i);
      }
    }
    m.colour = method_colour(index);
    out.push_back(m);
  }
  return out;
}

std::vector<MethodData> with_uncertainty(const std::vector<MethodData>& methods) {
  std::vector<MethodData> out;
  for (const auto& m : methods) {
    if (m.eval->has_uncertainty) out.push_back(m);
  }
  return out;
}

}  // namespace stun::ui
