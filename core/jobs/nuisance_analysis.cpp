#include "core/jobs/nuisance_analysis.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

#include "core/eval/rank_correlation.h"
#include "core/eval/uncertainty.h"
#include "core/jobs/derived_methods.h"
#include "core/util/error.h"

namespace stun {
namespace fs = std::filesystem;

const std::vector<std::string>& nuisance_columns() {
  static const std::vector<std::string> cols{"occluded_fraction", "view_openness", "contrast",
                                             "blur_sigma_px", "haze"};
  return cols;
}

namespace {

std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) out.push_back(cell);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

std::string format_rho(double v) {
  if (!std::isfinite(v)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%+.3f", v);
  return buf;
}

}  // namespace

std::map<std::string, std::vector<double>> read_query_nuisances(
    const fs::path& csv, const std::vector<std::string>& q_images) {
  std::ifstream in(csv);
  if (!in) throw StunError(csv.string() + ": cannot open the query nuisance file");
  std::string line;
  if (!std::getline(in, line)) throw StunError(csv.string() + ": empty file");
  const auto header = split_csv_line(line);
  auto column = [&](const std::string& name) {
    for (size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return i;
    throw StunError(csv.string() + ": no column '" + name + "'");
  };
  const size_t image_col = column("image");
  std::vector<size_t> cols;
  for (const auto& c : nuisance_columns()) cols.push_back(column(c));
  std::unordered_map<std::string, std::vector<double>> by_image;
  int64_t line_no = 1;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty()) continue;
    const auto cells = split_csv_line(line);
    if (cells.size() < header.size()) {
      throw StunError(csv.string() + ":" + std::to_string(line_no) + ": has " +
                      std::to_string(cells.size()) + " cells, expected " +
                      std::to_string(header.size()));
    }
    std::vector<double> values;
    for (size_t c : cols) {
      try {
        size_t used = 0;
        values.push_back(std::stod(cells[c], &used));
        if (used != cells[c].size()) throw std::invalid_argument("trailing");
      } catch (const std::exception&) {
        throw StunError(csv.string() + ":" + std::to_string(line_no) + ": '" + header[c] +
                        "' is not a number: '" + cells[c] + "'");
      }
    }
    by_image[cells[image_col]] = std::move(values);
  }
  std::map<std::string, std::vector<double>> out;
  for (const auto& c : nuisance_columns()) out[c].reserve(q_images.size());
  for (const auto& name : q_images) {
    const auto it = by_image.find(name);
    if (it == by_image.end()) throw StunError(csv.string() + ": no row for query '" + name + "'");
    for (size_t i = 0; i < cols.size(); ++i) out[nuisance_columns()[i]].push_back(it->second[i]);
  }
  return out;
}

std::vector<NuisanceRow> nuisance_correlations(
    const RunFile& run, const std::map<std::string, std::vector<double>>& nuisances) {
  std::vector<NuisanceRow> rows;
  for (const auto& m : run.methods) {
    const std::vector<double> u = query_uncertainty(m);
    if (u.empty()) continue;
    NuisanceRow row;
    row.method = m.name;
    for (const auto& c : nuisance_columns()) {
      const auto it = nuisances.find(c);
      if (it == nuisances.end()) throw StunError("nuisance column '" + c + "' not given");
      row.rho.push_back(spearman(u, it->second));
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

std::string format_nuisance_csv(const std::vector<NuisanceRow>& rows) {
  std::ostringstream out;
  out << "method";
  for (const auto& c : nuisance_columns()) out << ",spearman_" << c;
  out << "\n";
  for (const auto& r : rows) {
    out << r.method;
    for (double v : r.rho) {
      out << ",";
      if (std::isfinite(v)) out << v;
    }
    out << "\n";
  }
  return out.str();
}

std::string format_nuisance_markdown(const std::vector<NuisanceRow>& rows) {
  std::ostringstream out;
  out << "| method |";
  for (const auto& c : nuisance_columns()) out << " " << c << " |";
  out << "\n|---|";
  for (size_t i = 0; i < nuisance_columns().size(); ++i) out << "---|";
  out << "\n";
  for (const auto& r : rows) {
    out << "| " << r.method << " |";
    for (double v : r.rho) out << " " << format_rho(v) << " |";
    out << "\n";
  }
  return out.str();
}

}  // namespace stun
