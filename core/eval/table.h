#pragma once
// Table I of the paper (recall@1/5/10, mAP@1/5/10, AP, ECE for each) for a
// set of evaluated methods, as terminal text, Markdown, CSV and LaTeX.

#include <string>
#include <vector>

#include "core/eval/evaluation.h"

namespace stun {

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
