#include "core/eval/table.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace stun {
namespace {

// One numeric cell of the table: its value (NaN when not applicable) and
// whether a higher value is better.
struct Column {
  std::string header;
  bool higher_better;
  double (*get)(const MethodEvaluation&, int n);
  int n;
};

double get_recall(const MethodEvaluation& e, int n) { return e.recall.at(n); }
double get_map(const MethodEvaluation& e, int n) { return e.map.at(n); }
double get_ap(const MethodEvaluation& e, int) { return e.pr.ap; }
double ece_of(const MethodEvaluation& e, MetricSpec m) {
  if (!e.has_uncertainty) return NAN;
  const Calibration* c = e.calibration.find(m);
  return c ? c->ece : NAN;
}
double get_ece_recall(const MethodEvaluation& e, int n) {
  return ece_of(e, {MetricSpec::Kind::Recall, n});
}
double get_ece_map(const MethodEvaluation& e, int n) {
  return ece_of(e, {MetricSpec::Kind::Map, n});
}
double get_ece_ap(const MethodEvaluation& e, int) { return ece_of(e, {MetricSpec::Kind::Ap, 0}); }

// Column groups as in the paper: "r@1/5/10" holds three columns.
struct Group {
  std::string title;
  std::vector<Column> cols;
};

std::vector<Group> groups_for(const std::vector<TableRow>& rows) {
  std::vector<int> ns = rows.empty() ? std::vector<int>{1, 5, 10} : rows.front().eval->n_values;
  std::string suffix;
  for (size_t i = 0; i < ns.size(); ++i) suffix += (i ? "/" : "") + std::to_string(ns[i]);
  Group r{"r@" + suffix, {}}, m{"mAP@" + suffix, {}}, ap{"AP", {}};
  Group er{"ECE r@" + suffix, {}}, em{"ECE mAP@" + suffix, {}}, eap{"ECE AP", {}};
  for (int n : ns) {
    r.cols.push_back({"r@" + std::to_string(n), true, get_recall, n});
    m.cols.push_back({"mAP@" + std::to_string(n), true, get_map, n});
    er.cols.push_back({"ECE_r@" + std::to_string(n), false, get_ece_recall, n});
    em.cols.push_back({"ECE_mAP@" + std::to_string(n), false, get_ece_map, n});
  }
  ap.cols.push_back({"AP", true, get_ap, 0});
  eap.cols.push_back({"ECE_AP", false, get_ece_ap, 0});
  return {r, m, ap, er, em, eap};
}

std::string fixed3(double v) {
  if (std::isnan(v)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f", v);
  return buf;
}

// Whether `row` holds the best value of column c (compared at the printed
// 3 decimals, so ties are all best). No bold with a single row.
bool is_best(const std::vector<TableRow>& rows, const Column& c, size_t row) {
  const double v = c.get(*rows[row].eval, c.n);
  if (std::isnan(v) || rows.size() < 2) return false;
  const double mine = std::round(v * 1000.0);
  for (const auto& other : rows) {
    const double o = c.get(*other.eval, c.n);
    if (std::isnan(o)) continue;
    const double theirs = std::round(o * 1000.0);
    if (c.higher_better ? theirs > mine : theirs < mine) return false;
  }
  return true;
}

std::string group_cell(const std::vector<TableRow>& rows, const Group& g, size_t row,
                       const std::string& bold_open, const std::string& bold_close) {
  std::string cell;
  for (size_t i = 0; i < g.cols.size(); ++i) {
    const double v = g.cols[i].get(*rows[row].eval, g.cols[i].n);
    std::string s = fixed3(v);
    if (is_best(rows, g.cols[i], row)) s = bold_open + s + bold_close;
    cell += (i ? " / " : "") + s;
  }
  return cell;
}

std::string pad(const std::string& s, size_t w) {
  return s.size() >= w ? s : s + std::string(w - s.size(), ' ');
}

}  // namespace

std::string format_table_text(const std::vector<TableRow>& rows) {
  const auto groups = groups_for(rows);
  std::vector<std::vector<std::string>> cells;
  std::vector<std::string> header{"method"};
  for (const auto& g : groups) header.push_back(g.title);
  cells.push_back(header);
  for (size_t r = 0; r < rows.size(); ++r) {
    std::vector<std::string> line{rows[r].method};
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
    out << "| " << rows[r].method << " |";
    for (const auto& g : groups) out << " " << group_cell(rows, g, r, "**", "**") << " |";
    out << "\n";
  }
  return out.str();
}

std::string format_table_csv(const std::vector<TableRow>& rows) {
  const auto groups = groups_for(rows);
  std::ostringstream out;
  out << "method";
  for (const auto& g : groups)
    for (const auto& c : g.cols) out << "," << c.header;
  out << "\n";
  for (const auto& row : rows) {
    std::string name = row.method;
    if (name.find_first_of(",\"") != std::string::npos) {
      std::string q = "\"";
      for (char ch : name) q += (ch == '"') ? std::string("\"\"") : std::string(1, ch);
      name = q + "\"";
    }
    out << name;
    for (const auto& g : groups) {
      for (const auto& c : g.cols) {
        const double v = c.get(*row.eval, c.n);
        out << ",";
        if (!std::isnan(v)) {
          char buf[40];
          std::snprintf(buf, sizeof buf, "%.9g", v);
          out << buf;
        }
      }
    }
    out << "\n";
  }
  return out.str();
}

std::string format_table_latex(const std::vector<TableRow>& rows) {
  const auto groups = groups_for(rows);
  auto escape = [](const std::string& s) {
    std::string o;
    for (char c : s) {
      if (c == '_' || c == '&' || c == '%' || c == '#' || c == '$') o += '\\';
      o += c;
    }
    return o;
  };
  std::ostringstream out;
  out << "% requires \\usepackage{booktabs}\n\\begin{tabular}{l" << std::string(groups.size(), 'c')
      << "}\n\\toprule\n";
  out << "Method";
  for (const auto& g : groups) {
    std::string t = g.title;
    const bool lower_better = !g.cols.front().higher_better;
    out << " & " << escape(t) << (lower_better ? " $\\downarrow$" : " $\\uparrow$");
  }
  out << " \\\\\n\\midrule\n";
  for (size_t r = 0; r < rows.size(); ++r) {
    out << escape(rows[r].method);
    for (const auto& g : groups) out << " & " << group_cell(rows, g, r, "\\textbf{", "}");
    out << " \\\\\n";
  }
  out << "\\bottomrule\n\\end{tabular}\n";
  return out.str();
}

std::string format_table_html(const std::vector<TableRow>& rows) {
  const auto groups = groups_for(rows);
  auto escape = [](const std::string& s) {
    std::string o;
    for (char c : s) {
      if (c == '<')
        o += "&lt;";
      else if (c == '>')
        o += "&gt;";
      else if (c == '&')
        o += "&amp;";
      else if (c == '"')
        o += "&quot;";
      else
        o += c;
    }
    return o;
  };
  std::ostringstream out;
  out << "<table class=\"metrics\">\n<thead><tr><th>method</th>";
  for (const auto& g : groups) {
    out << "<th>" << escape(g.title) << (g.cols.front().higher_better ? " &uarr;" : " &darr;")
        << "</th>";
  }
  out << "</tr></thead>\n<tbody>\n";
  for (size_t r = 0; r < rows.size(); ++r) {
    out << "<tr><td>" << escape(rows[r].method) << "</td>";
    for (const auto& g : groups) out << "<td>" << group_cell(rows, g, r, "<b>", "</b>") << "</td>";
    out << "</tr>\n";
  }
  out << "</tbody>\n</table>\n";
  return out.str();
}

}  // namespace stun
