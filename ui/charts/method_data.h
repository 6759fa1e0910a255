#pragma once
// What a chart needs of one method: its name, evaluation, stored record and
// colour. The colour follows the method's position in the run file, so a
// method keeps its colour in every figure and view.

#include <QColor>
#include <QString>

#include <vector>

#include "core/jobs/evaluate_run.h"

namespace stun::ui {

struct MethodData {
  QString name;   // the method's name, as the run file and the evaluation key it
  QString label;  // the name as figures show it (shown_text): for titles and legends
  const MethodEvaluation* eval = nullptr;
  const MethodRecord* record = nullptr;  // null when the run has no record of it
  QColor colour;
};

// One entry per evaluated method, in evaluation order, coloured by the
// method's index in the run file. `run` and `evaluated` must outlive the result.
std::vector<MethodData> method_data(const RunFile& run, const EvaluatedRun& evaluated);

// The methods with an uncertainty (Ds > 0).
std::vector<MethodData> with_uncertainty(const std::vector<MethodData>& methods);

}  // namespace stun::ui
