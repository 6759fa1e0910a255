#pragma once
// Curve figures: the STUN threshold precision-recall curves, query cleaning
// (recall@1 as the most uncertain queries are removed, improvement printed
// above each curve, oracle dashed) and training curves.

#include <memory>
#include <vector>

#include "core/io/run_file.h"
#include "ui/charts/figure.h"
#include "ui/charts/method_data.h"

QT_BEGIN_NAMESPACE
class QChart;
QT_END_NAMESPACE

namespace stun::ui {

// objectName "pr". One line per method named "<method> (AP x.xxx)" through
// the (recall, precision) pairs of its threshold PR curve.
QChart* make_pr_chart(const std::vector<MethodData>& methods);
std::unique_ptr<Figure> make_pr_figure(const std::vector<MethodData>& methods);

// objectName "decision". Per method with uncertainty: "<method> (AUC-PR
// x.xxx)" through its top-1 decision curve (decision.h: accept the top-1
// match when u <= t), from (recall 0, precision 1) as its AUC-PR counts it.
QChart* make_decision_chart(const std::vector<MethodData>& methods);
std::unique_ptr<Figure> make_decision_figure(const std::vector<MethodData>& methods);

// objectName "cleaning". Per method with uncertainty: "<method>" through
// (fraction, recall@1), "<method> oracle" dashed, and a one-point label
// series "<method> improvement" at the last point whose label is the
// improvement ("+0.123").
QChart* make_cleaning_chart(const std::vector<MethodData>& methods);
std::unique_ptr<Figure> make_cleaning_figure(const std::vector<MethodData>& methods);

// One training run, named "training_<run>": chart "loss" with the series
// whose name contains "loss", chart "metrics" with the others, against
// "epoch" (or 1, 2, ... when the run has no epoch series).
std::unique_ptr<Figure> make_training_figure(const TrainingCurves& curves);

}  // namespace stun::ui
