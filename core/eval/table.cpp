#include "core/eval/table.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "core/eval/uncertainty.h"
#include "core/util/error.h"

namespace stun {
namespace {

using Better = TableColumn::Better;
using Kind = MetricSpec::Kind;

double ece_of(const MethodEvaluation& e, MetricSpec m, bool equal_mass = false) {
  if (!e.has_uncertainty) return NAN;
  const Calibration* c = (equal_mass ? e.equal_mass : e.calibration).find(m);
  return c ? c->ece : NAN;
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
  if (u.empty()) return NAN;
  return max ? *std::max_element(u.begin(), u.end()) : *std::min_element(u.begin(), u.end());
}

std::string joined(const std::vector<int>& ns) {
  std::string s;
  for (size_t i = 0; i < ns.size(); ++i) s += (i ? "/" : "") + std::to_string(ns[i]);
  return s;
}

// The experiment's columns beyond Table I.
std::vector<TableColumn> extra_columns() {
  auto one = [](std::string key, std::string title, Better b, bool scale,
                std::function<double(const MethodEvaluation&)> get) {
    TableColumn c{std::move(key), std::move(title), "", b, scale, std::move(get)};
    c.group = c.title;
    return c;
  };
  return {
      one("ECE_r@1_equal_mass", "ECE r@1 (equal-mass)", Better::Lower, false,
          [](const MethodEvaluation& e) {
            return ece_of(e, {Kind::Recall, 1}, true);
          }),
      one("cleaning_gain", "cleaning +", Better::Higher, false,
          [](const MethodEvaluation& e) {
            return e.has_uncertainty ? e.cleaning.improvement : NAN;
          }),
      one("AUSE", "AUSE", Better::Lower, false,
          [](const MethodEvaluation& e) { return e.has_uncertainty ? e.cleaning.ause : NAN; }),
      one("u_spread", "u spread", Better::Neither, true,
          [](const MethodEvaluation& e) {
            return e.has_uncertainty ? uncertainty_spread(evaluated_u(e)) : NAN;
          }),
      one("u_min", "u min", Better::Neither, true,
          [](const MethodEvaluation& e) { return u_extreme(e, false); }),
      one("u_max", "u max", Better::Neither, true,
          [](const MethodEvaluation& e) { return u_extreme(e, true); }),
  };
}

// The top-1 decision metrics (decision.h), one group after Table I's.
std::vector<TableColumn> decision_columns_impl() {
  const std::string g = "AUC-PR / AUROC / R@100%P / EP";
  return {
      {"AUC-PR", "AUC-PR", g, Better::Higher, false,
       [](const MethodEvaluation& e) { return e.decision.auc_pr; }},
      {"AUROC", "AUROC", g, Better::Higher, false,
       [](const MethodEvaluation& e) { return e.decision.auroc; }},
      {"R@100P", "R@100%P", g, Better::Higher, false,
       [](const MethodEvaluation& e) { return e.decision.recall_at_100p; }},
      {"EP", "EP", g, Better::Higher, false,
       [](const MethodEvaluation& e) { return e.decision.ep; }},
  };
}

// Table I's columns in groups as the paper prints them ("r@1/5/10"), then
// the decision metrics' group.
struct Group {
  std::string title;
  std::vector<TableColumn> cols;
};

std::vector<Group> groups_for(const std::vector<TableRow>& rows) {
  const std::vector<int> ns =
      rows.empty() ? std::vector<int>{1, 5, 10} : rows.front().eval->n_values;
  std::vector<Group> groups;
  for (TableColumn& c : metrics_table_columns(ns)) {
    if (groups.empty() || groups.back().title != c.group) groups.push_back({c.group, {}});
    groups.back().cols.push_back(std::move(c));
  }
  return groups;
}

std::string fixed3(double v) {
  if (std::isnan(v)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f", v);
  return buf;
}

// Whether `row` holds the best value of column c (compared at the printed
// 3 decimals, so ties are all best). No bold with a single row.
bool is_best(const std::vector<TableRow>& rows, const TableColumn& c, size_t row) {
  const double v = c.get(*rows[row].eval);
  if (std::isnan(v) || rows.size() < 2 || c.better == Better::Neither) return false;
  const double mine = std::round(v * 1000.0);
  for (const auto& other : rows) {
    const double o = c.get(*other.eval);
    if (std::isnan(o)) continue;
    const double theirs = std::round(o * 1000.0);
    if (c.better == Better::Higher ? theirs > mine : theirs < mine) return false;
  }
  return true;
}

std::string group_cell(const std::vector<TableRow>& rows, const Group& g, size_t row,
                       const std::string& bold_open, const std::string& bold_close,
                       const std::string& mark = "*") {
  std::string cell;
  for (size_t i = 0; i < g.cols.size(); ++i) {
    const double v = g.cols[i].get(*rows[row].eval);
    std::string s = fixed3(v);
    if (is_best(rows, g.cols[i], row)) s = bold_open + s + bold_close;
    if (table_cell_marked(g.cols[i], *rows[row].eval)) s += mark;
    cell += (i ? " / " : "") + s;
  }
  return cell;
}

bool any_marked(const std::vector<TableRow>& rows) {
  for (const auto& r : rows)
    for (const auto& c : decision_columns_impl())
      if (table_cell_marked(c, *r.eval)) return true;
  return false;
}

std::string pad(const std::string& s, size_t w) {
  return s.size() >= w ? s : s + std::string(w - s.size(), ' ');
}

}  // namespace

std::vector<TableColumn> table1_columns(const std::vector<int>& ns) {
  const std::string all = joined(ns);
  std::vector<TableColumn> r, m, er, em;
  for (int n : ns) {
    const std::string at = "@" + std::to_string(n);
    r.push_back({"r" + at, "r" + at, "r@" + all, Better::Higher, false,
                 [n](const MethodEvaluation& e) { return e.recall.at(n); }});
    m.push_back({"mAP" + at, "mAP" + at, "mAP@" + all, Better::Higher, false,
                 [n](const MethodEvaluation& e) { return e.map.at(n); }});
    er.push_back({"ECE_r" + at, "ECE r" + at, "ECE r@" + all, Better::Lower, false,
                  [n](const MethodEvaluation& e) {
                    return ece_of(e, {Kind::Recall, n});
                  }});
    em.push_back({"ECE_mAP" + at, "ECE mAP" + at, "ECE mAP@" + all, Better::Lower, false,
                  [n](const MethodEvaluation& e) {
                    return ece_of(e, {Kind::Map, n});
                  }});
  }
  std::vector<TableColumn> out;
  out.insert(out.end(), r.begin(), r.end());
  out.insert(out.end(), m.begin(), m.end());
  out.push_back(
      {"AP", "AP", "AP", Better::Higher, false, [](const MethodEvaluation& e) { return e.pr.ap; }});
  out.insert(out.end(), er.begin(), er.end());
  out.insert(out.end(), em.begin(), em.end());
  out.push_back({"ECE_AP", "ECE AP", "ECE AP", Better::Lower, false, [](const MethodEvaluation& e) {
                   return ece_of(e, {Kind::Ap, 0});
                 }});
  return out;
}

std::vector<TableColumn> decision_columns() { return decision_columns_impl(); }

bool table_cell_marked(const TableColumn& c, const MethodEvaluation& e) {
  return e.decision_by_distance &&
         (c.key == "AUC-PR" || c.key == "AUROC" || c.key == "R@100P" || c.key == "EP");
}

std::vector<TableColumn> metrics_table_columns(const std::vector<int>& ns) {
  std::vector<TableColumn> c = table1_columns(ns);
  for (TableColumn& x : decision_columns()) c.push_back(std::move(x));
  return c;
}

const std::vector<TableColumn>& all_table_columns() {
  static const std::vector<TableColumn> all = [] {
    std::vector<TableColumn> c = metrics_table_columns();
    for (TableColumn& x : extra_columns()) c.push_back(std::move(x));
    return c;
  }();
  return all;
}

std::vector<TableColumn> table_columns(const std::vector<std::string>& keys) {
  std::vector<TableColumn> out;
  for (const std::string& k : keys) {
    const auto& all = all_table_columns();
    const auto it =
        std::find_if(all.begin(), all.end(), [&](const TableColumn& c) { return c.key == k; });
    if (it == all.end()) throw StunError("unknown table column '" + k + "'");
    out.push_back(*it);
  }
  return out;
}

std::string csv_number(double v) {
  if (std::isnan(v)) return "";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

std::string format_table_text(const std::vector<TableRow>& rows) {
  const auto groups = groups_for(rows);
  std::vector<std::vector<std::string>> cells;
  std::vector<std::string> header{"method"};
  for (const auto& g : groups) header.push_back(g.title);
  cells.push_back(header);
  for (size_t r = 0; r < rows.size(); ++r) {
    std::vector<std::string> line{shown(rows[r].method)};
    for (const auto& g : groups) line.push_back(group_cell(rows, g, r, "", ""));
    cells.push_back(line);
  }
  std::vector<size_t> width(header.size(), 0);
  for (const auto& line : cells) {
    for (size_t i = 0; i < line.size(); ++i) width[i] = std::max(width[i], line[i].size());
  }
  std::ostringstream out;
  for (size_t l = 0; l < cells.size(); ++l) {
    for (size_t i = 0; i < cells[l].size(); ++i) {
      out << (i ? "  " : "")
          << (i + 1 < cells[l].size() ? pad(cells[l][i], width[i]) : cells[l][i]);
    }
    out << "\n";
    if (l == 0) {
      size_t total = 0;
      for (size_t w : width) total += w + 2;
      out << std::string(total - 2, '-') << "\n";
    }
  }
  if (any_marked(rows)) out << kDecisionByDistanceNote << "\n";
  return out.str();
}

std::string format_table_markdown(const std::vector<TableRow>& rows) {
  const auto groups = groups_for(rows);
  std::ostringstream out;
  out << "| method |";
  for (const auto& g : groups) out << " " << g.title << " |";
  out << "\n|---|";
  for (size_t i = 0; i < groups.size(); ++i) out << "---|";
  out << "\n";
  for (size_t r = 0; r < rows.size(); ++r) {
    out << "| " << markdown_text(rows[r].method) << " |";
    for (const auto& g : groups) out << " " << group_cell(rows, g, r, "**", "**", "\\*") << " |";
    out << "\n";
  }
  if (any_marked(rows)) out << "\n\\" << kDecisionByDistanceNote << "\n";
  return out.str();
}

std::string format_table_csv(const std::vector<TableRow>& rows) {
  const std::vector<int> ns =
      rows.empty() ? std::vector<int>{1, 5, 10} : rows.front().eval->n_values;
  const std::vector<TableColumn> cols = metrics_table_columns(ns);
  std::ostringstream out;
  out << "method";
  for (const auto& c : cols) out << "," << c.key;
  out << "\n";
  for (const auto& row : rows) {
    out << csv_field(row.method);
    for (const auto& c : cols) out << "," << csv_number(c.get(*row.eval));
    out << "\n";
  }
  return out.str();
}

std::string format_table_latex(const std::vector<TableRow>& rows) {
  const auto groups = groups_for(rows);
  std::ostringstream out;
  out << "% requires \\usepackage{booktabs}\n\\begin{tabular}{l" << std::string(groups.size(), 'c')
      << "}\n\\toprule\n";
  out << "Method";
  for (const auto& g : groups) {
    std::string t = g.title;
    const bool lower_better = g.cols.front().better == Better::Lower;
    out << " & " << latex_text(t) << (lower_better ? " $\\downarrow$" : " $\\uparrow$");
  }
  out << " \\\\\n\\midrule\n";
  for (size_t r = 0; r < rows.size(); ++r) {
    out << latex_text(rows[r].method);
    for (const auto& g : groups) out << " & " << group_cell(rows, g, r, "\\textbf{", "}", "$^{*}$");
    out << " \\\\\n";
  }
  out << "\\bottomrule\n\\end{tabular}\n";
  if (any_marked(rows)) out << "% " << kDecisionByDistanceNote << "\n";
  return out.str();
}

std::string format_table_html(const std::vector<TableRow>& rows) {
  const auto groups = groups_for(rows);
  std::ostringstream out;
  out << "<table class=\"metrics\">\n<thead><tr><th>method</th>";
  for (const auto& g : groups) {
    out << "<th>" << html_text(g.title)
        << (g.cols.front().better == Better::Higher ? " &uarr;" : " &darr;") << "</th>";
  }
  out << "</tr></thead>\n<tbody>\n";
  for (size_t r = 0; r < rows.size(); ++r) {
    out << "<tr><td>" << html_text(rows[r].method) << "</td>";
    for (const auto& g : groups)
      out << "<td>" << group_cell(rows, g, r, "<b>", "</b>", "<sup>*</sup>") << "</td>";
    out << "</tr>\n";
  }
  out << "</tbody>\n</table>\n";
  if (any_marked(rows))
    out << "<p class=\"table-note\">" << html_text(kDecisionByDistanceNote) << "</p>\n";
  return out.str();
}

}  // namespace stun
