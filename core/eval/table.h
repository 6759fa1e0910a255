#pragma once
// Metrics tables: Table I of the paper (recall@1/5/10, mAP@1/5/10, AP, ECE
// for each), then the top-1 decision metrics (AUC-PR, R@100%P, EP), and the
// experiment's extra columns, from one column registry
// that `stun eval`, the report, the GUI's overview and `stun experiment`
// all use. Terminal text, Markdown, LaTeX and HTML group Table I's columns
// as the paper does ("r@1/5/10"); CSV has one dialect everywhere: one
// column per number under its key, numbers at full precision (%.9g), empty
// where a method has no such number.

#include <functional>
#include <string>
#include <vector>

#include "core/eval/evaluation.h"
#include "core/util/text.h"  // csv_field, shown: names from files in every format

namespace stun {

struct TableColumn {
  enum class Better { Higher, Lower, Neither };
  std::string key;    // the CSV header: "r@1", "ECE_r@1", "ECE_r@1_equal_mass", "u_spread"
  std::string title;  // for people: "r@1", "ECE r@1", "ECE r@1 (equal-mass)", "u spread"
  std::string group;  // Table I's group ("r@1/5/10", "ECE AP"); the title otherwise
  Better better = Better::Higher;
  bool scale = false;  // the uncertainty's own scale: 6 significant digits, not 3 decimals
  std::function<double(const MethodEvaluation&)> get;  // NaN when the method has none
};

// Table I's columns for the N values `ns`: r@N..., mAP@N..., AP, ECE r@N...,
// ECE mAP@N..., ECE AP.
std::vector<TableColumn> table1_columns(const std::vector<int>& ns = {1, 5, 10});
// The top-1 decision metrics (decision.h): AUC-PR, AUROC, R@100P (recall at
// 100% precision), EP (extended precision); one group, higher is better.
std::vector<TableColumn> decision_columns();
// Whether a cell is marked "*": a decision metric of a method without an
// uncertainty, which ranks by its top-1 distance (kDecisionByDistanceNote).
bool table_cell_marked(const TableColumn& c, const MethodEvaluation& e);
inline constexpr const char* kDecisionByDistanceNote =
    "* AUC-PR, AUROC, R@100%P and EP of a method without an uncertainty rank its queries by "
    "the top-1 distance (the L2 score).";
// The metrics table: Table I's columns, then the decision metrics.
std::vector<TableColumn> metrics_table_columns(const std::vector<int>& ns = {1, 5, 10});
// Every registered column: the metrics table's (N = 1, 5, 10), then
// ECE_r@1_equal_mass, cleaning_gain, AUSE, u_spread, u_min and u_max.
const std::vector<TableColumn>& all_table_columns();
// The registered columns with these keys, in this order. Throws StunError
// naming an unknown key.
std::vector<TableColumn> table_columns(const std::vector<std::string>& keys);
// A number as the CSV dialect writes it: %.9g, "" for NaN.
std::string csv_number(double v);

struct TableRow {
  std::string method;
  const MethodEvaluation* eval = nullptr;
};

// Aligned plain text for the terminal.
std::string format_table_text(const std::vector<TableRow>& rows);
// GitHub Markdown; the best value of each column in bold.
std::string format_table_markdown(const std::vector<TableRow>& rows);
// One column per number, full precision, for spreadsheets.
std::string format_table_csv(const std::vector<TableRow>& rows);
// booktabs tabular; best value of each column in \textbf as in the paper.
std::string format_table_latex(const std::vector<TableRow>& rows);
// An HTML <table>; the best value of each column in <b>.
std::string format_table_html(const std::vector<TableRow>& rows);

}  // namespace stun
