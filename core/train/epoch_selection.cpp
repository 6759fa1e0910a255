#include "core/train/epoch_selection.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/util/error.h"

namespace stun {
namespace {

// A NaN ECE (no calibration could be computed) never beats a number.
double ece_key(const EpochScore& s) {
  return std::isnan(s.ece) ? std::numeric_limits<double>::infinity() : s.ece;
}

// Whether `a` makes `b` unnecessary: at least b's recall, at most b's ECE,
// and on a full tie the earlier epoch stays.
bool dominates(const EpochScore& a, const EpochScore& b) {
  if (a.recall1 < b.recall1 || ece_key(a) > ece_key(b)) return false;
  if (a.recall1 > b.recall1 || ece_key(a) < ece_key(b)) return true;
  return a.epoch < b.epoch;
}

// Lower ECE, then higher recall@1, then the earlier epoch.
bool better(const EpochScore& a, const EpochScore& b) {
  if (ece_key(a) != ece_key(b)) return ece_key(a) < ece_key(b);
  if (a.recall1 != b.recall1) return a.recall1 > b.recall1;
  return a.epoch < b.epoch;
}

}  // namespace

EpochSelector::EpochSelector(const std::string& rule, double tolerance)
    : rule_(rule), tolerance_(tolerance) {
  if (rule != "ece" && rule != "recall")
    throw StunError("--select must be 'ece' or 'recall', got '" + rule + "'");
  if (!(tolerance >= 0)) throw StunError("the recall tolerance of epoch selection must be >= 0");
}

EpochSelector::Decision EpochSelector::add(const EpochScore& s) {
  Decision d;
  const int old_best = best_;
  std::vector<EpochScore> next;
  if (rule_ == "recall") {
    if (s.recall1 > max_recall_) {
      max_recall_ = s.recall1;
      next = {s};
    } else {
      next = candidates_;
    }
  } else {
    max_recall_ = std::max(max_recall_, s.recall1);
    std::vector<EpochScore> all = candidates_;
    all.push_back(s);
    // Within the band (a small slack for rounding), and not dominated.
    const double floor = max_recall_ - tolerance_ - 1e-12;
    for (const EpochScore& e : all) {
      if (e.recall1 < floor) continue;
      const bool beaten = std::any_of(all.begin(), all.end(), [&](const EpochScore& f) {
        return f.epoch != e.epoch && dominates(f, e);
      });
      if (!beaten) next.push_back(e);
    }
  }
  for (const EpochScore& c : candidates_) {
    const bool kept = std::any_of(next.begin(), next.end(),
                                  [&](const EpochScore& e) { return e.epoch == c.epoch; });
    if (!kept) d.dropped.push_back(c.epoch);
  }
  d.keep = std::any_of(next.begin(), next.end(),
                       [&](const EpochScore& e) { return e.epoch == s.epoch; });
  candidates_ = std::move(next);
  const auto b = std::min_element(candidates_.begin(), candidates_.end(), better);
  best_ = rule_ == "recall" ? candidates_.front().epoch : b->epoch;
  d.best = best_;
  d.best_changed = best_ != old_best;
  return d;
}

nlohmann::ordered_json EpochSelector::to_json() const {
  nlohmann::ordered_json j;
  j["rule"] = rule_;
  j["recall_tolerance"] = tolerance_;
  j["best_recall@1"] = max_recall_;
  j["best_epoch"] = best_;
  j["candidates"] = nlohmann::ordered_json::array();
  for (const EpochScore& c : candidates_)
    j["candidates"].push_back({{"epoch", c.epoch}, {"recall@1", c.recall1}, {"ece", c.ece}});
  return j;
}

EpochSelector EpochSelector::from_json(const nlohmann::json& j, const std::string& what) {
  try {
    EpochSelector s(j.at("rule").get<std::string>(), j.at("recall_tolerance").get<double>());
    s.max_recall_ = j.at("best_recall@1").get<double>();
    s.best_ = j.at("best_epoch").get<int>();
    for (const auto& c : j.at("candidates")) {
      // A NaN ECE is stored as JSON null.
      const auto& ece = c.at("ece");
      s.candidates_.push_back({c.at("epoch").get<int>(), c.at("recall@1").get<double>(),
                               ece.is_null() ? std::nan("") : ece.get<double>()});
    }
    return s;
  } catch (const nlohmann::json::exception& e) {
    throw StunError(what + ": the epoch selection record is damaged: " + e.what());
  }
}

}  // namespace stun
