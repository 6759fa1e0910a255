#include "core/jobs/decide.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <random>
#include <sstream>

#include "core/util/error.h"
#include "core/util/text.h"

namespace stun {
namespace {

// The evaluated queries of a method as the accept rules take them.
ScoredQueries scored(const MethodEvaluation& e, const std::vector<int64_t>& queries) {
  ScoredQueries s;
  s.score.reserve(queries.size());
  s.correct.reserve(queries.size());
  for (int64_t q : queries) {
    s.score.push_back(e.decision_score[size_t(q)]);
    s.correct.push_back(e.correct[size_t(q)]);
  }
  return s;
}

// Mean and sample sd of one field over the results.
template <class Get>
std::pair<double, double> mean_sd(const std::vector<AcceptResult>& rs, Get get) {
  std::vector<double> v;
  for (const auto& r : rs)
    if (const double x = get(r); std::isfinite(x)) v.push_back(x);
  if (v.empty()) return {std::nan(""), 0.0};
  const double mean = std::accumulate(v.begin(), v.end(), 0.0) / double(v.size());
  double ss = 0;
  for (double x : v) ss += (x - mean) * (x - mean);
  return {mean, v.size() > 1 ? std::sqrt(ss / double(v.size() - 1)) : 0.0};
}

RuleSummary summarise(const std::vector<AcceptResult>& rs) {
  RuleSummary s;
  s.rule = rs.front().rule;
  s.runs = int(rs.size());
  for (const auto& r : rs) s.runs_with_threshold += r.any ? 1 : 0;
  std::tie(s.threshold, s.threshold_sd) =
      mean_sd(rs, [](const AcceptResult& r) { return r.any ? r.threshold : std::nan(""); });
  std::tie(s.accepted_fraction, s.accepted_fraction_sd) =
      mean_sd(rs, [](const AcceptResult& r) { return r.accepted_fraction; });
  std::tie(s.realized_fdr, s.realized_fdr_sd) =
      mean_sd(rs, [](const AcceptResult& r) { return r.realized_fdr; });
  std::tie(s.power, s.power_sd) = mean_sd(rs, [](const AcceptResult& r) { return r.power; });
  s.last = rs.back();
  return s;
}

std::string general(double v);

const MethodEvaluation* evaluation_of(const EvaluatedRun& run, const std::string& name) {
  for (const auto& m : run.methods)
    if (m.first == name) return &m.second;
  return nullptr;
}

const MethodRecord* record_of(const RunFile& run, const std::string& name) {
  return run.find_method(name);
}

std::string list_of(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + shown(n);
  return s.empty() ? std::string("none") : s;
}

void check_same_dataset(const RunFile& cal_run, const EvaluatedRun& cal, const RunFile& study_run,
                        const EvaluatedRun& study) {
  if (cal.info.name != study.info.name)
    throw StunError("the calibration run is of dataset '" + shown(cal.info.name) +
                    "', the run under study of '" + shown(study.info.name) +
                    "': calibrate on another split of the same dataset");
  if (std::fabs(cal.info.radius_m - study.info.radius_m) > 1e-9)
    throw StunError("the calibration run counts positives within " + general(cal.info.radius_m) +
                    " m, the run under study within " + general(study.info.radius_m) +
                    " m: give both the same --radius");
  // The methods of `from` that `in` lacks.
  auto lacking = [](const EvaluatedRun& from, const EvaluatedRun& in) {
    std::vector<std::string> out;
    for (const auto& m : from.methods)
      if (!evaluation_of(in, m.first)) out.push_back(m.first);
    return out;
  };
  const std::vector<std::string> only_study = lacking(study, cal);
  if (!only_study.empty())
    throw StunError("the calibration run has no method " + list_of(only_study) + " (it has " + [&] {
      std::vector<std::string> n;
      for (const auto& m : cal.methods) n.push_back(m.first);
      return list_of(n);
    }() + "): embed the calibration split with the same models");
  for (const auto& [name, e] : study.methods) {
    const MethodRecord* a = record_of(cal_run, name);
    const MethodRecord* b = record_of(study_run, name);
    if (!a || !b) continue;
    if (a->kind != b->kind || a->dim != b->dim || a->sigma_dim != b->sigma_dim)
      throw StunError("method '" + shown(name) + "' is " + shown(a->kind) +
                      " (D = " + std::to_string(a->dim) + ", Ds = " + std::to_string(a->sigma_dim) +
                      ") in the calibration run and " + shown(b->kind) +
                      " (D = " + std::to_string(b->dim) + ", Ds = " + std::to_string(b->sigma_dim) +
                      ") in the run under study: not the same model");
  }
}

nlohmann::ordered_json rule_json(const RuleSummary& s, bool split) {
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::ordered_json(v) : nullptr; };
  nlohmann::ordered_json j;
  j["rule"] = to_string(s.rule);
  j["threshold"] = s.runs_with_threshold > 0 ? num(s.threshold) : nullptr;
  j["accepted_fraction"] = s.accepted_fraction;
  j["realized_fdr"] = s.realized_fdr;
  j["power"] = s.power;
  if (split) {
    j["splits"] = s.runs;
    j["splits_with_threshold"] = s.runs_with_threshold;
    j["threshold_sd"] = s.threshold_sd;
    j["accepted_fraction_sd"] = s.accepted_fraction_sd;
    j["realized_fdr_sd"] = s.realized_fdr_sd;
    j["power_sd"] = s.power_sd;
  } else {
    j["num_accepted"] = s.last.num_accepted;
    j["num_accepted_wrong"] = s.last.num_accepted_wrong;
    j["num_correct"] = s.last.num_correct;
    if (s.rule == AcceptRule::FixedThreshold) {
      j["calibration_accepted"] = s.last.calibration_accepted;
      j["calibration_wrong"] = s.last.calibration_wrong;
      j["calibration_upper_bound"] = s.last.calibration_bound;
    }
  }
  return j;
}

std::string fixed3(double v) {
  if (!std::isfinite(v)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f", v);
  return buf;
}

std::string general(double v) {
  if (!std::isfinite(v)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

}  // namespace

DecideResult decide(const RunFile& calibration_run, const EvaluatedRun& calibration,
                    const RunFile& study_run, const EvaluatedRun& study, const DecideOptions& opt) {
  check_same_dataset(calibration_run, calibration, study_run, study);
  DecideResult out;
  out.options = opt;
  for (const auto& [name, e] : study.methods) {
    const MethodEvaluation& ce = *evaluation_of(calibration, name);
    const ScoredQueries cal = scored(ce, ce.queries), st = scored(e, e.queries);
    MethodDecision d;
    d.method = name;
    d.by_distance = e.decision_by_distance;
    d.calibration_queries = int64_t(cal.score.size());
    d.study_queries = int64_t(st.score.size());
    d.conformal = summarise({conformal_selection(cal, st, opt.alpha)});
    d.fixed = summarise({fixed_threshold(cal, st, opt.alpha, opt.delta, opt.grid)});
    out.methods.push_back(std::move(d));
  }
  return out;
}

QueryDecisions decide_queries(const MethodEvaluation& study, const MethodEvaluation* calibration,
                              AcceptRule rule, const DecideOptions& opt) {
  QueryDecisions out;
  out.rule = rule;
  auto apply = [&](const MethodEvaluation& cal_e, const std::vector<int64_t>& cal_q,
                   const std::vector<int64_t>& st_q) {
    const ScoredQueries cal = scored(cal_e, cal_q), st = scored(study, st_q);
    const AcceptResult r = rule == AcceptRule::Conformal
                               ? conformal_selection(cal, st, opt.alpha)
                               : fixed_threshold(cal, st, opt.alpha, opt.delta, opt.grid);
    out.thresholds.push_back(r.any ? r.threshold : std::nan(""));
    for (size_t i = 0; i < st_q.size(); ++i)
      if (r.accepted[i]) out.accepted.push_back(st_q[i]);
  };
  if (calibration) {
    apply(*calibration, calibration->queries, study.queries);
  } else {
    if (study.queries.size() < 4)
      throw StunError(std::to_string(study.queries.size()) +
                      " evaluated queries: too few to split into calibration and study");
    out.cross_fitted = true;
    std::vector<int64_t> order = study.queries;
    std::mt19937_64 rng(opt.seed);
    std::shuffle(order.begin(), order.end(), rng);
    const auto half = std::ptrdiff_t(order.size() / 2);
    std::vector<int64_t> a(order.begin(), order.begin() + half),
        b(order.begin() + half, order.end());
    std::sort(a.begin(), a.end());
    std::sort(b.begin(), b.end());
    apply(study, a, b);
    apply(study, b, a);
  }
  out.queries = study.queries;
  std::sort(out.queries.begin(), out.queries.end());
  std::sort(out.accepted.begin(), out.accepted.end());
  for (int64_t q : out.queries) out.num_correct += study.correct[size_t(q)] ? 1 : 0;
  for (int64_t q : out.accepted) out.num_accepted_wrong += study.correct[size_t(q)] ? 0 : 1;
  const double n_acc = double(out.accepted.size());
  out.accepted_fraction = out.queries.empty() ? 0.0 : n_acc / double(out.queries.size());
  out.realized_fdr = n_acc > 0 ? double(out.num_accepted_wrong) / n_acc : 0.0;
  out.power = out.num_correct > 0
                  ? (n_acc - double(out.num_accepted_wrong)) / double(out.num_correct)
                  : 0.0;
  return out;
}

DecideResult decide_by_splits(const EvaluatedRun& run, const DecideOptions& opt) {
  if (opt.repeats < 1) throw StunError("--repeats must be at least 1");
  DecideResult out;
  out.split = true;
  out.options = opt;
  for (const auto& [name, e] : run.methods) {
    if (e.queries.size() < 4)
      throw StunError("method '" + shown(name) + "' has " + std::to_string(e.queries.size()) +
                      " evaluated queries: too few to split into calibration and study");
    std::mt19937_64 rng(opt.seed);
    std::vector<AcceptResult> conformal, fixed;
    std::vector<int64_t> order = e.queries;
    const size_t half = order.size() / 2;
    for (int r = 0; r < opt.repeats; ++r) {
      std::shuffle(order.begin(), order.end(), rng);
      const std::vector<int64_t> cal_q(order.begin(), order.begin() + std::ptrdiff_t(half));
      const std::vector<int64_t> st_q(order.begin() + std::ptrdiff_t(half), order.end());
      const ScoredQueries cal = scored(e, cal_q), st = scored(e, st_q);
      conformal.push_back(conformal_selection(cal, st, opt.alpha));
      fixed.push_back(fixed_threshold(cal, st, opt.alpha, opt.delta, opt.grid));
    }
    MethodDecision d;
    d.method = name;
    d.by_distance = e.decision_by_distance;
    d.calibration_queries = int64_t(half);
    d.study_queries = int64_t(order.size() - half);
    d.conformal = summarise(conformal);
    d.fixed = summarise(fixed);
    out.methods.push_back(std::move(d));
  }
  return out;
}

nlohmann::ordered_json DecideResult::to_json() const {
  nlohmann::ordered_json j;
  j["alpha"] = options.alpha;
  j["delta"] = options.delta;
  j["grid"] = options.grid;
  j["calibration"] =
      split ? "random halvings of the run's evaluated queries" : "a separate calibration run";
  if (split) {
    j["splits"] = options.repeats;
    j["seed"] = options.seed;
  }
  nlohmann::ordered_json ms = nlohmann::ordered_json::object();
  for (const auto& m : methods) {
    nlohmann::ordered_json x;
    x["ranked_by"] = m.by_distance ? "top-1 distance" : "uncertainty";
    x["calibration_queries"] = m.calibration_queries;
    x["study_queries"] = m.study_queries;
    x["conformal"] = rule_json(m.conformal, split);
    x["fixed_threshold"] = rule_json(m.fixed, split);
    ms[m.method] = std::move(x);
  }
  j["methods"] = std::move(ms);
  return j;
}

std::string format_decisions(const DecideResult& r) {
  std::ostringstream out;
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "accept the top-1 match when its score <= threshold, FDR at most alpha = %.3g "
                "(fixed threshold: with probability %.3g)\n",
                r.options.alpha, 1.0 - r.options.delta);
  out << buf;
  if (r.split)
    out << r.options.repeats << " random halvings of the evaluated queries (seed " << r.options.seed
        << "): means" << (r.options.repeats > 1 ? " (sd)" : "") << "\n";
  size_t w = 6;
  for (const auto& m : r.methods) w = std::max(w, shown(m.method).size() + (m.by_distance ? 1 : 0));
  std::snprintf(buf, sizeof buf, "\n%-*s  %-16s %12s %10s %16s %16s\n", int(w), "method", "rule",
                "threshold", "accepted", "realized FDR", "power");
  out << buf;
  out << std::string(w + 76, '-') << "\n";
  auto cell = [&](double v, double sd) {
    return r.split && r.options.repeats > 1 ? fixed3(v) + " (" + fixed3(sd) + ")" : fixed3(v);
  };
  bool any_distance = false;
  for (const auto& m : r.methods) {
    any_distance = any_distance || m.by_distance;
    for (const RuleSummary* s : {&m.conformal, &m.fixed}) {
      const std::string name =
          s == &m.conformal ? shown(m.method) + (m.by_distance ? "*" : "") : std::string();
      const std::string t =
          s->runs_with_threshold == 0 ? std::string("none") : general(s->threshold);
      std::snprintf(buf, sizeof buf, "%-*s  %-16s %12s %10s %16s %16s\n", int(w), name.c_str(),
                    to_string(s->rule).c_str(), t.c_str(),
                    cell(s->accepted_fraction, s->accepted_fraction_sd).c_str(),
                    cell(s->realized_fdr, s->realized_fdr_sd).c_str(),
                    cell(s->power, s->power_sd).c_str());
      out << buf;
    }
  }
  if (any_distance)
    out << "* no uncertainty: the score is the stored top-1 distance (squared L2)\n";
  out << "(conformal: Jin and Candes, JMLR 2023, expected FDR <= alpha, threshold set by the "
         "queries under study; fixed-threshold: learn-then-test with Clopper-Pearson bounds, "
         "one threshold a robot can keep; \"none\": no threshold passes the bound on the "
         "calibration queries)\n";
  return out.str();
}

}  // namespace stun
