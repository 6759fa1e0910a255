#include "core/jobs/nuisance_analysis.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <unordered_map>

#include "core/eval/rank_correlation.h"
#include "core/eval/uncertainty.h"
#include "core/io/csv.h"
#include "core/jobs/derived_methods.h"
#include "core/util/error.h"
#include "core/util/text.h"

namespace stun {
namespace fs = std::filesystem;

const std::vector<std::string>& nuisance_columns() {
  static const std::vector<std::string> cols{"occluded_fraction", "view_openness", "contrast",
                                             "blur_sigma_px", "haze"};
  return cols;
}

namespace {

std::string format_rho(double v) {
  if (!std::isfinite(v)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%+.3f", v);
  return buf;
}

}  // namespace

std::map<std::string, std::vector<double>> read_query_nuisances(
    const fs::path& csv, const std::vector<std::string>& q_images) {
  const CsvTable t = read_csv(csv);
  const size_t image_col = t.column("image");
  std::vector<size_t> cols;
  for (const auto& c : nuisance_columns()) cols.push_back(t.column(c));
  std::unordered_map<std::string, size_t> row_of;
  for (size_t r = 0; r < t.num_rows(); ++r) row_of[t.rows[r][image_col]] = r;
  std::map<std::string, std::vector<double>> out;
  for (const auto& c : nuisance_columns()) out[c].reserve(q_images.size());
  for (const auto& name : q_images) {
    const auto it = row_of.find(name);
    if (it == row_of.end()) throw StunError(csv.string() + ": no row for query '" + name + "'");
    for (size_t i = 0; i < cols.size(); ++i) {
      out[nuisance_columns()[i]].push_back(t.number(it->second, cols[i]));
    }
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
    out << csv_field(r.method);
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
    out << "| " << markdown_text(r.method) << " |";
    for (double v : r.rho) out << " " << format_rho(v) << " |";
    out << "\n";
  }
  return out.str();
}

std::vector<std::pair<std::string, std::vector<double>>> correlatable_attributes(
    const PlaceDataset& d) {
  std::vector<std::pair<std::string, std::vector<double>>> out;
  for (const Attribute& a : d.q_attributes) {
    if (!a.is_text()) {
      out.emplace_back(a.name, a.numbers);
      continue;
    }
    const auto levels = a.levels();
    if (levels.size() < 2 || levels.size() > 12) continue;
    for (const auto& level : levels) {
      std::vector<double> v(a.labels.size());
      for (size_t i = 0; i < v.size(); ++i) v[i] = a.labels[i] == level ? 1.0 : 0.0;
      out.emplace_back(a.name + "=" + level, std::move(v));
    }
  }
  return out;
}

AttributeCorrelations attribute_correlations(const RunFile& run) {
  AttributeCorrelations c;
  const auto attrs = correlatable_attributes(run.dataset);
  for (const auto& a : attrs) {
    c.attributes.push_back(a.first);
    int64_t n = 0;
    for (double v : a.second) n += std::isfinite(v) ? 1 : 0;
    c.counts.push_back(n);
  }
  if (attrs.empty()) return c;
  for (const auto& m : run.methods) {
    const std::vector<double> u = query_uncertainty(m);
    if (u.empty()) continue;
    NuisanceRow row;
    row.method = m.name;
    for (const auto& a : attrs) {
      std::vector<double> x, y;
      for (size_t i = 0; i < u.size() && i < a.second.size(); ++i) {
        if (!std::isfinite(a.second[i]) || !std::isfinite(u[i])) continue;
        x.push_back(u[i]);
        y.push_back(a.second[i]);
      }
      row.rho.push_back(x.size() >= 2 ? spearman(x, y) : std::nan(""));
    }
    c.rows.push_back(std::move(row));
  }
  return c;
}

std::string format_attribute_correlations(const AttributeCorrelations& c) {
  size_t w = std::string("attribute").size();
  for (const auto& a : c.attributes) w = std::max(w, shown(a).size());
  std::ostringstream out;
  auto pad = [](const std::string& s, size_t n) {
    return s + std::string(n > s.size() ? n - s.size() : 0, ' ');
  };
  out << pad("attribute", w) << "  queries";
  std::vector<size_t> widths;
  for (const auto& r : c.rows) {
    const std::string method = shown(r.method);
    widths.push_back(std::max<size_t>(method.size(), 6));
    out << "  " << pad(method, widths.back());
  }
  out << "\n";
  for (size_t i = 0; i < c.attributes.size(); ++i) {
    char n[24];
    std::snprintf(n, sizeof n, "%7lld", static_cast<long long>(c.counts[i]));
    out << pad(shown(c.attributes[i]), w) << "  " << n;
    for (size_t j = 0; j < c.rows.size(); ++j)
      out << "  " << pad(format_rho(c.rows[j].rho[i]), widths[j]);
    out << "\n";
  }
  return out.str();
}

std::string attribute_correlations_csv(const AttributeCorrelations& c) {
  std::ostringstream out;
  out << "attribute,queries";
  for (const auto& r : c.rows) out << "," << csv_field("spearman_" + r.method);
  out << "\n";
  out.precision(9);
  for (size_t i = 0; i < c.attributes.size(); ++i) {
    out << csv_field(c.attributes[i]) << "," << c.counts[i];
    for (const auto& r : c.rows) {
      out << ",";
      if (std::isfinite(r.rho[i])) out << r.rho[i];
    }
    out << "\n";
  }
  return out.str();
}

AttributeScatter attribute_scatter(const MethodEvaluation& e, const Attribute& a, int num_bins) {
  if (!e.has_uncertainty) throw StunError("the method has no uncertainty to plot");
  if (a.is_text()) throw StunError("attribute '" + a.name + "' is text, not a number");
  AttributeScatter s;
  for (int64_t q : e.queries) {
    if (size_t(q) >= a.numbers.size() || !std::isfinite(a.numbers[size_t(q)])) continue;
    s.queries.push_back(q);
    s.x.push_back(a.numbers[size_t(q)]);
    s.u.push_back(e.u[size_t(q)]);
    s.correct.push_back(e.correct[size_t(q)]);
  }
  s.rho = s.x.size() >= 2 ? spearman(s.u, s.x) : std::nan("");
  std::vector<size_t> order(s.x.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](size_t i, size_t j) { return s.x[i] < s.x[j]; });
  std::vector<double> distinct;
  for (size_t i : order)
    if (distinct.empty() || distinct.back() != s.x[i]) distinct.push_back(s.x[i]);
  // Bin boundaries in `order`: at value changes, or every n / num_bins points.
  std::vector<size_t> starts;
  const size_t n = order.size();
  if (int(distinct.size()) <= num_bins) {
    for (size_t k = 0; k < n; ++k)
      if (k == 0 || s.x[order[k]] != s.x[order[k - 1]]) starts.push_back(k);
  } else {
    for (int b = 0; b < num_bins; ++b) starts.push_back(n * size_t(b) / size_t(num_bins));
  }
  starts.push_back(n);
  for (size_t b = 0; b + 1 < starts.size(); ++b) {
    if (starts[b + 1] <= starts[b]) continue;
    double sx = 0, su = 0;
    for (size_t k = starts[b]; k < starts[b + 1]; ++k) {
      sx += s.x[order[k]];
      su += s.u[order[k]];
    }
    const double m = double(starts[b + 1] - starts[b]);
    s.bin_x.push_back(sx / m);
    s.bin_u.push_back(su / m);
  }
  return s;
}

}  // namespace stun
