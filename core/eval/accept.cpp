#include "core/eval/accept.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/util/error.h"

namespace stun {
namespace {

void check_set(const ScoredQueries& s, const char* what) {
  if (s.score.empty()) throw StunError(std::string("the ") + what + " queries are empty");
  if (s.score.size() != s.correct.size())
    throw StunError(std::string("the ") + what + " queries have " + std::to_string(s.score.size()) +
                    " scores for " + std::to_string(s.correct.size()) + " correctness flags");
  for (size_t i = 0; i < s.score.size(); ++i)
    if (!std::isfinite(s.score[i]))
      throw StunError(std::string("the ") + what + " query " + std::to_string(i) +
                      " has a non-finite score");
}

void check_level(double v, const char* name) {
  if (!(v > 0.0 && v < 1.0))
    throw StunError(std::string(name) + " must be between 0 and 1 (exclusive), got " +
                    std::to_string(v));
}

// Fills the counts and rates of `r` from its accepted flags.
void summarise(AcceptResult& r, const ScoredQueries& study) {
  r.num_queries = int64_t(study.score.size());
  for (size_t j = 0; j < study.score.size(); ++j) {
    const bool right = study.correct[j] != 0;
    r.num_correct += right ? 1 : 0;
    if (!r.accepted[j]) continue;
    ++r.num_accepted;
    r.num_accepted_wrong += right ? 0 : 1;
  }
  r.accepted_fraction = double(r.num_accepted) / double(r.num_queries);
  r.realized_fdr = r.num_accepted ? double(r.num_accepted_wrong) / double(r.num_accepted) : 0.0;
  r.power =
      r.num_correct ? double(r.num_accepted - r.num_accepted_wrong) / double(r.num_correct) : 0.0;
}

// The continued fraction of the incomplete beta function (modified Lentz).
double beta_fraction(double a, double b, double x) {
  constexpr double tiny = 1e-300, eps = 1e-15;
  const double qab = a + b, qap = a + 1.0, qam = a - 1.0;
  double c = 1.0, d = 1.0 - qab * x / qap;
  if (std::fabs(d) < tiny) d = tiny;
  d = 1.0 / d;
  double h = d;
  for (int m = 1; m <= 1000; ++m) {
    const double m2 = 2.0 * m;
    double aa = m * (b - m) * x / ((qam + m2) * (a + m2));
    d = 1.0 + aa * d;
    if (std::fabs(d) < tiny) d = tiny;
    c = 1.0 + aa / c;
    if (std::fabs(c) < tiny) c = tiny;
    d = 1.0 / d;
    h *= d * c;
    aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
    d = 1.0 + aa * d;
    if (std::fabs(d) < tiny) d = tiny;
    c = 1.0 + aa / c;
    if (std::fabs(c) < tiny) c = tiny;
    d = 1.0 / d;
    const double step = d * c;
    h *= step;
    if (std::fabs(step - 1.0) < eps) break;
  }
  return h;
}

}  // namespace

std::string to_string(AcceptRule r) {
  return r == AcceptRule::Conformal ? "conformal" : "fixed-threshold";
}

double incomplete_beta(double a, double b, double x) {
  if (!(a > 0 && b > 0)) throw StunError("incomplete beta: a and b must be positive");
  if (x <= 0.0) return 0.0;
  if (x >= 1.0) return 1.0;
  const double front = std::exp(std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) +
                                a * std::log(x) + b * std::log1p(-x));
  if (x < (a + 1.0) / (a + b + 2.0)) return front * beta_fraction(a, b, x) / a;
  return 1.0 - front * beta_fraction(b, a, 1.0 - x) / b;
}

double clopper_pearson_upper(int64_t successes, int64_t trials, double level) {
  if (trials <= 0 || successes >= trials) return 1.0;
  // P(Binomial(n, p) <= k) = 1 - I_p(k + 1, n - k), increasing in p for
  // I: find the p where I_p(k + 1, n - k) = 1 - level.
  const double a = double(successes) + 1.0, b = double(trials - successes);
  double lo = 0.0, hi = 1.0;
  for (int i = 0; i < 200 && hi - lo > 1e-15; ++i) {
    const double mid = 0.5 * (lo + hi);
    (incomplete_beta(a, b, mid) < 1.0 - level ? lo : hi) = mid;
  }
  return hi;
}

AcceptResult conformal_selection(const ScoredQueries& calibration, const ScoredQueries& study,
                                 double alpha) {
  check_set(calibration, "calibration");
  check_set(study, "study");
  check_level(alpha, "alpha");
  std::vector<double> wrong;
  for (size_t i = 0; i < calibration.score.size(); ++i)
    if (!calibration.correct[i]) wrong.push_back(calibration.score[i]);
  std::sort(wrong.begin(), wrong.end());
  const double n = double(calibration.score.size());
  const size_t m = study.score.size();
  std::vector<double> p(m);
  for (size_t j = 0; j < m; ++j) {
    const auto below = std::upper_bound(wrong.begin(), wrong.end(), study.score[j]);
    p[j] = (1.0 + double(below - wrong.begin())) / (n + 1.0);
  }
  // Benjamini-Hochberg: the largest r with p_(r) <= alpha r / m.
  std::vector<double> sorted = p;
  std::sort(sorted.begin(), sorted.end());
  size_t r = 0;
  for (size_t k = m; k >= 1; --k) {
    if (sorted[k - 1] <= alpha * double(k) / double(m)) {
      r = k;
      break;
    }
  }
  AcceptResult out;
  out.rule = AcceptRule::Conformal;
  out.alpha = alpha;
  out.accepted.assign(m, 0);
  const double cut = alpha * double(r) / double(m);
  for (size_t j = 0; j < m && r > 0; ++j) {
    if (p[j] > cut) continue;
    out.accepted[j] = 1;
    out.threshold = out.any ? std::max(out.threshold, study.score[j]) : study.score[j];
    out.any = true;
  }
  summarise(out, study);
  return out;
}

AcceptResult fixed_threshold(const ScoredQueries& calibration, const ScoredQueries& study,
                             double alpha, double delta, int grid) {
  check_set(calibration, "calibration");
  check_set(study, "study");
  check_level(alpha, "alpha");
  check_level(delta, "delta");
  if (grid < 1) throw StunError("the threshold grid needs at least one threshold");
  const size_t n = calibration.score.size();
  std::vector<size_t> order(n);
  for (size_t i = 0; i < n; ++i) order[i] = i;
  std::sort(order.begin(), order.end(),
            [&](size_t a, size_t b) { return calibration.score[a] < calibration.score[b]; });
  // Wrong among the i most certain, for every i.
  std::vector<int64_t> wrong_before(n + 1, 0);
  for (size_t i = 0; i < n; ++i)
    wrong_before[i + 1] = wrong_before[i] + (calibration.correct[order[i]] ? 0 : 1);
  AcceptResult out;
  out.rule = AcceptRule::FixedThreshold;
  out.alpha = alpha;
  out.delta = delta;
  const double level = delta / double(grid);
  for (int g = 1; g <= grid; ++g) {
    const size_t rank = size_t(std::ceil(double(g) * double(n) / double(grid)));
    const double t = calibration.score[order[std::max<size_t>(rank, 1) - 1]];
    // Every calibration query with a score at or below t (ties included).
    const size_t accepted =
        size_t(std::upper_bound(order.begin(), order.end(), t,
                                [&](double v, size_t i) { return v < calibration.score[i]; }) -
               order.begin());
    const int64_t wrong = wrong_before[accepted];
    const double bound = clopper_pearson_upper(wrong, int64_t(accepted), level);
    if (bound > alpha || (out.any && t <= out.threshold)) continue;
    out.any = true;
    out.threshold = t;
    out.calibration_accepted = int64_t(accepted);
    out.calibration_wrong = wrong;
    out.calibration_bound = bound;
  }
  out.accepted.assign(study.score.size(), 0);
  for (size_t j = 0; j < study.score.size() && out.any; ++j)
    out.accepted[j] = study.score[j] <= out.threshold ? 1 : 0;
  summarise(out, study);
  return out;
}

}  // namespace stun
