// Table I and the ablation as tables over seeds: the columns, mean and
// sample standard deviation per method, CSV / Markdown / LaTeX.

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "core/eval/table.h"
#include "core/jobs/experiment.h"

namespace stun {

std::string table1_label(const std::string& name) {
  for (const auto& m : table1_methods())
    if (m.name == name) return m.label;
  const size_t colon = name.rfind(':');
  if (colon != std::string::npos && colon > 0) {
    const std::string base = name.substr(0, colon);
    std::string kind = name.substr(colon + 1);
    for (char& c : kind) c = char(std::toupper(static_cast<unsigned char>(c)));
    return table1_label(base) + " (" + kind + ")";
  }
  return name;
}

DerivedOptions default_table1_derived() {
  DerivedOptions d;
  d.bases = {"triplet"};
  d.explicit_bases = true;
  return d;
}

namespace {

// The experiment's columns, from the one registry (core/eval/table.h):
// Table I's and the decision metrics, with calibration over equal-mass bins,
// cleaning and AUSE; the
// ablation's recall, calibration both ways and cleaning, then how much the
// uncertainty varies at all.
std::vector<TableColumn> columns_of(const std::string& experiment) {
  if (experiment == "ablation")
    return table_columns({"r@1", "ECE_r@1", "ECE_r@1_equal_mass", "cleaning_gain", "AUSE",
                          "u_spread", "u_min", "u_max"});
  std::vector<TableColumn> c = metrics_table_columns();
  for (TableColumn& x : table_columns({"ECE_r@1_equal_mass", "cleaning_gain", "AUSE"}))
    c.push_back(std::move(x));
  return c;
}

struct Stat {
  double mean = std::nan(""), sd = std::nan("");
  int n = 0;
};

// Mean and sample standard deviation of column `c` of method `name` over seeds.
Stat stat_of(const std::vector<Table1SeedResult>& seeds, const std::string& name,
             const TableColumn& c) {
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

// Whether method `name`'s cell of column c is marked (table_cell_marked).
bool marked(const std::vector<Table1SeedResult>& seeds, const std::string& name,
            const TableColumn& c) {
  for (const auto& s : seeds)
    for (const auto& [n, e] : s.evaluated.methods)
      if (n == name) return table_cell_marked(c, e);
  return false;
}

bool any_marked(const std::vector<Table1SeedResult>& seeds, const std::vector<std::string>& names,
                const std::vector<TableColumn>& cols) {
  for (const auto& n : names)
    for (const auto& c : cols)
      if (marked(seeds, n, c)) return true;
  return false;
}

std::vector<std::string> method_names(const std::vector<Table1SeedResult>& seeds) {
  std::vector<std::string> names;
  if (seeds.empty()) return names;
  for (const auto& [n, e] : seeds.front().evaluated.methods) names.push_back(n);
  return names;
}

// The uncertainty's own scale (u min/max, spread) needs significant digits;
// the metrics are shown to three decimals.
std::string cell(const Stat& s, bool several, const TableColumn& c) {
  if (s.n == 0) return "-";
  const char* f = c.scale ? "%.6g" : "%.3f";
  const std::string fmt = several && std::isfinite(s.sd) ? std::string(f) + " ± " + f : f;
  char buf[96];
  std::snprintf(buf, sizeof buf, fmt.c_str(), s.mean, s.sd);
  return buf;
}

// Index of the best mean per column (-1 when none).
std::vector<int> best_rows(const std::vector<Table1SeedResult>& seeds,
                           const std::vector<std::string>& names,
                           const std::vector<TableColumn>& cols) {
  std::vector<int> best;
  for (const TableColumn& c : cols) {
    int b = -1;
    if (c.better == TableColumn::Better::Neither) {
      best.push_back(b);
      continue;
    }
    double bv = 0;
    for (size_t i = 0; i < names.size(); ++i) {
      const Stat s = stat_of(seeds, names[i], c);
      if (s.n == 0) continue;
      const bool better = c.better == TableColumn::Better::Lower ? s.mean < bv : s.mean > bv;
      if (b < 0 || better) b = int(i), bv = s.mean;
    }
    best.push_back(b);
  }
  return best;
}

}  // namespace

std::string format_seed_table_csv(const std::vector<Table1SeedResult>& seeds,
                                  const std::string& experiment) {
  const auto cols = columns_of(experiment);
  std::ostringstream out;
  out << "method,label,seeds";
  for (const TableColumn& c : cols) out << "," << c.key << "," << c.key << "_sd";
  out << "\n";
  for (const auto& name : method_names(seeds)) {
    out << csv_field(name) << "," << csv_field(table1_label(name)) << "," << seeds.size();
    for (const TableColumn& c : cols) {
      const Stat s = stat_of(seeds, name, c);
      out << "," << csv_number(s.n > 0 ? s.mean : std::nan("")) << "," << csv_number(s.sd);
    }
    out << "\n";
  }
  return out.str();
}

std::string format_seed_table_markdown(const std::vector<Table1SeedResult>& seeds,
                                       const std::string& experiment) {
  const auto cols = columns_of(experiment);
  const auto names = method_names(seeds);
  const auto best = best_rows(seeds, names, cols);
  const bool several = seeds.size() > 1;
  std::ostringstream out;
  out << "| method |";
  for (const TableColumn& c : cols) out << " " << c.title << " |";
  out << "\n|---|";
  for (size_t i = 0; i < cols.size(); ++i) out << "---|";
  out << "\n";
  for (size_t r = 0; r < names.size(); ++r) {
    out << "| " << table1_label(names[r]) << " |";
    for (size_t i = 0; i < cols.size(); ++i) {
      std::string v = cell(stat_of(seeds, names[r], cols[i]), several, cols[i]);
      if (best[i] == int(r)) v = "**" + v + "**";
      if (marked(seeds, names[r], cols[i])) v += "\\*";
      out << " " << v << " |";
    }
    out << "\n";
  }
  out << "\n"
      << seeds.size() << " seed" << (several ? "s (mean ± sample standard deviation)" : "")
      << "; ECE with STUN's zoomed bins (10); cleaning + = recall@1 gain when the 90% most "
         "uncertain queries are removed.\n";
  if (any_marked(seeds, names, cols)) out << "\n\\" << kDecisionByDistanceNote << "\n";
  return out.str();
}

std::string format_seed_table_latex(const std::vector<Table1SeedResult>& seeds,
                                    const std::string& experiment) {
  const auto cols = columns_of(experiment);
  const auto names = method_names(seeds);
  const auto best = best_rows(seeds, names, cols);
  const bool several = seeds.size() > 1;
  std::ostringstream out;
  out << "\\begin{tabular}{l" << std::string(cols.size(), 'c') << "}\n\\toprule\nMethod";
  for (const TableColumn& c : cols) out << " & " << c.title;
  out << " \\\\\n\\midrule\n";
  for (size_t r = 0; r < names.size(); ++r) {
    out << table1_label(names[r]);
    for (size_t i = 0; i < cols.size(); ++i) {
      std::string v = cell(stat_of(seeds, names[r], cols[i]), several, cols[i]);
      const auto pm = v.find("±");
      if (pm != std::string::npos) v = v.substr(0, pm) + "$\\pm$" + v.substr(pm + 2);
      if (best[i] == int(r)) v = "\\textbf{" + v + "}";
      if (marked(seeds, names[r], cols[i])) v += "$^{*}$";
      out << " & " << v;
    }
    out << " \\\\\n";
  }
  out << "\\bottomrule\n\\end{tabular}\n";
  if (any_marked(seeds, names, cols)) out << "% " << kDecisionByDistanceNote << "\n";
  return out.str();
}

}  // namespace stun
