// Table I and the ablation as tables over seeds: the columns, mean and
// sample standard deviation per method, CSV / Markdown / LaTeX.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "core/eval/uncertainty.h"
#include "core/jobs/experiment.h"

namespace stun {

std::string table1_label(const std::string& name) {
  for (const auto& m : table1_methods())
    if (m.name == name) return m.label;
  return name;
}

namespace {

// The metrics of one table cell; NaN when the method has none.
struct Column {
  std::string header;
  double (*get)(const MethodEvaluation&);
};

double ece(const MethodEvaluation& e, MetricSpec m, bool equal_mass = false) {
  if (!e.has_uncertainty) return std::nan("");
  const Calibration* c = (equal_mass ? e.equal_mass : e.calibration).find(m);
  return c ? c->ece : std::nan("");
}

// The evaluated queries' scalar uncertainties (empty without one).
std::vector<double> evaluated_u(const MethodEvaluation& e) {
  std::vector<double> u;
  if (!e.has_uncertainty) return u;
  for (int64_t q : e.queries) u.push_back(e.u[size_t(q)]);
  return u;
}

double u_extreme(const MethodEvaluation& e, bool max) {
  const auto u = evaluated_u(e);
  if (u.empty()) return std::nan("");
  return max ? *std::max_element(u.begin(), u.end()) : *std::min_element(u.begin(), u.end());
}

const std::vector<Column>& table1_columns();

// The ablation's columns: recall, calibration both ways and cleaning as in
// Table I, then how much the uncertainty varies at all.
const std::vector<Column>& ablation_columns() {
  static const std::vector<Column> c = [] {
    std::vector<Column> out;
    for (const char* h : {"r@1", "ECE r@1", "ECE r@1 (equal-mass)", "cleaning +", "AUSE"}) {
      for (const Column& t : table1_columns())
        if (t.header == h) out.push_back(t);
    }
    out.push_back({"u spread", [](const MethodEvaluation& e) {
                     return e.has_uncertainty ? uncertainty_spread(evaluated_u(e)) : std::nan("");
                   }});
    out.push_back({"u min", [](const MethodEvaluation& e) { return u_extreme(e, false); }});
    out.push_back({"u max", [](const MethodEvaluation& e) { return u_extreme(e, true); }});
    return out;
  }();
  return c;
}

const std::vector<Column>& columns_of(const std::string& experiment) {
  return experiment == "ablation" ? ablation_columns() : table1_columns();
}

const std::vector<Column>& table1_columns() {
  using K = MetricSpec::Kind;
  static const std::vector<Column> c{
      {"r@1", [](const MethodEvaluation& e) { return e.recall.at(1); }},
      {"r@5", [](const MethodEvaluation& e) { return e.recall.at(5); }},
      {"r@10", [](const MethodEvaluation& e) { return e.recall.at(10); }},
      {"mAP@1", [](const MethodEvaluation& e) { return e.map.at(1); }},
      {"mAP@5", [](const MethodEvaluation& e) { return e.map.at(5); }},
      {"mAP@10", [](const MethodEvaluation& e) { return e.map.at(10); }},
      {"AP", [](const MethodEvaluation& e) { return e.pr.ap; }},
      {"ECE r@1",
       [](const MethodEvaluation& e) {
         return ece(e, {K::Recall, 1});
       }},
      {"ECE r@5",
       [](const MethodEvaluation& e) {
         return ece(e, {K::Recall, 5});
       }},
      {"ECE r@10",
       [](const MethodEvaluation& e) {
         return ece(e, {K::Recall, 10});
       }},
      {"ECE mAP@1",
       [](const MethodEvaluation& e) {
         return ece(e, {K::Map, 1});
       }},
      {"ECE mAP@5",
       [](const MethodEvaluation& e) {
         return ece(e, {K::Map, 5});
       }},
      {"ECE mAP@10",
       [](const MethodEvaluation& e) {
         return ece(e, {K::Map, 10});
       }},
      {"ECE AP",
       [](const MethodEvaluation& e) {
         return ece(e, {K::Ap, 0});
       }},
      {"ECE r@1 (equal-mass)",
       [](const MethodEvaluation& e) {
         return ece(e, {K::Recall, 1}, true);
       }},
      {"cleaning +",
       [](const MethodEvaluation& e) {
         return e.has_uncertainty ? e.cleaning.improvement : std::nan("");
       }},
      {"AUSE",
       [](const MethodEvaluation& e) {
         return e.has_uncertainty ? e.cleaning.ause : std::nan("");
       }},
  };
  return c;
}

struct Stat {
  double mean = std::nan(""), sd = std::nan("");
  int n = 0;
};

// Mean and sample standard deviation of column `c` of method `name` over seeds.
Stat stat_of(const std::vector<Table1SeedResult>& seeds, const std::string& name, const Column& c) {
  std::vector<double> v;
  for (const auto& s : seeds) {
    for (const auto& [n, e] : s.evaluated.methods) {
      if (n != name) continue;
      const double x = c.get(e);
      if (std::isfinite(x)) v.push_back(x);
    }
  }
  Stat st;
  st.n = int(v.size());
  if (v.empty()) return st;
  double sum = 0;
  for (double x : v) sum += x;
  st.mean = sum / double(v.size());
  if (v.size() > 1) {
    double ss = 0;
    for (double x : v) ss += (x - st.mean) * (x - st.mean);
    st.sd = std::sqrt(ss / double(v.size() - 1));
  }
  return st;
}

std::vector<std::string> method_names(const std::vector<Table1SeedResult>& seeds) {
  std::vector<std::string> names;
  if (seeds.empty()) return names;
  for (const auto& [n, e] : seeds.front().evaluated.methods) names.push_back(n);
  return names;
}

// Lower is better for ECE and AUSE, higher for the rest.
bool lower_better(const std::string& header) {
  return header.rfind("ECE", 0) == 0 || header == "AUSE";
}

// The uncertainty's own scale (u min/max, spread) needs significant digits;
// the metrics are shown to three decimals.
bool is_scale_column(const std::string& header) { return header.rfind("u ", 0) == 0; }

std::string cell(const Stat& s, bool several, const std::string& header = "") {
  if (s.n == 0) return "-";
  const char* f = is_scale_column(header) ? "%.6g" : "%.3f";
  const std::string fmt = several && std::isfinite(s.sd) ? std::string(f) + " ± " + f : f;
  char buf[96];
  std::snprintf(buf, sizeof buf, fmt.c_str(), s.mean, s.sd);
  return buf;
}

// Index of the best mean per column (-1 when none).
std::vector<int> best_rows(const std::vector<Table1SeedResult>& seeds,
                           const std::vector<std::string>& names, const std::vector<Column>& cols) {
  std::vector<int> best;
  for (const Column& c : cols) {
    int b = -1;
    if (is_scale_column(c.header)) {  // no better or worse
      best.push_back(b);
      continue;
    }
    double bv = 0;
    for (size_t i = 0; i < names.size(); ++i) {
      const Stat s = stat_of(seeds, names[i], c);
      if (s.n == 0) continue;
      const bool better = lower_better(c.header) ? s.mean < bv : s.mean > bv;
      if (b < 0 || better) b = int(i), bv = s.mean;
    }
    best.push_back(b);
  }
  return best;
}

}  // namespace

std::string format_seed_table_csv(const std::vector<Table1SeedResult>& seeds,
                                  const std::string& experiment) {
  const auto& cols = columns_of(experiment);
  std::ostringstream out;
  out << "method,label,seeds";
  for (const Column& c : cols) out << "," << c.header << "," << c.header << " sd";
  out << "\n";
  for (const auto& name : method_names(seeds)) {
    out << name << "," << table1_label(name) << "," << seeds.size();
    for (const Column& c : cols) {
      const Stat s = stat_of(seeds, name, c);
      out << ",";
      if (s.n > 0) out << s.mean;
      out << ",";
      if (std::isfinite(s.sd)) out << s.sd;
    }
    out << "\n";
  }
  return out.str();
}

std::string format_seed_table_markdown(const std::vector<Table1SeedResult>& seeds,
                                       const std::string& experiment) {
  const auto& cols = columns_of(experiment);
  const auto names = method_names(seeds);
  const auto best = best_rows(seeds, names, cols);
  const bool several = seeds.size() > 1;
  std::ostringstream out;
  out << "| method |";
  for (const Column& c : cols) out << " " << c.header << " |";
  out << "\n|---|";
  for (size_t i = 0; i < cols.size(); ++i) out << "---|";
  out << "\n";
  for (size_t r = 0; r < names.size(); ++r) {
    out << "| " << table1_label(names[r]) << " |";
    for (size_t i = 0; i < cols.size(); ++i) {
      const std::string v = cell(stat_of(seeds, names[r], cols[i]), several, cols[i].header);
      out << " " << (best[i] == int(r) ? "**" + v + "**" : v) << " |";
    }
    out << "\n";
  }
  out << "\n"
      << seeds.size() << " seed" << (several ? "s (mean ± sample standard deviation)" : "")
      << "; ECE with STUN's zoomed bins (10); cleaning + = recall@1 gain when the 90% most "
         "uncertain queries are removed.\n";
  return out.str();
}

std::string format_seed_table_latex(const std::vector<Table1SeedResult>& seeds,
                                    const std::string& experiment) {
  const auto& cols = columns_of(experiment);
  const auto names = method_names(seeds);
  const auto best = best_rows(seeds, names, cols);
  const bool several = seeds.size() > 1;
  std::ostringstream out;
  out << "\\begin{tabular}{l" << std::string(cols.size(), 'c') << "}\n\\toprule\nMethod";
  for (const Column& c : cols) out << " & " << c.header;
  out << " \\\\\n\\midrule\n";
  for (size_t r = 0; r < names.size(); ++r) {
    out << table1_label(names[r]);
    for (size_t i = 0; i < cols.size(); ++i) {
      std::string v = cell(stat_of(seeds, names[r], cols[i]), several, cols[i].header);
      const auto pm = v.find("±");
      if (pm != std::string::npos) v = v.substr(0, pm) + "$\\pm$" + v.substr(pm + 2);
      out << " & " << (best[i] == int(r) ? "\\textbf{" + v + "}" : v);
    }
    out << " \\\\\n";
  }
  out << "\\bottomrule\n\\end{tabular}\n";
  return out.str();
}

}  // namespace stun
