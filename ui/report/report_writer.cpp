#include "ui/report/report_writer.h"

#include <QChart>

#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <set>
#include <sstream>

#include "core/eval/table.h"
#include "core/io/metrics_json.h"
#include "core/jobs/method_comparison.h"
#include "core/jobs/nuisance_analysis.h"
#include "core/retrieval/pooled_run.h"
#include "core/util/atomic_file.h"
#include "core/util/error.h"
#include "core/util/json_text.h"
#include "core/util/output_set.h"
#include "core/util/text.h"
#include "ui/charts/export.h"

#ifndef STUN_VERSION
#define STUN_VERSION "0.0.0"
#endif

namespace stun::ui {
namespace fs = std::filesystem;
namespace {

// Relative path as a URL: each character outside the unreserved set and
// '/' percent-encoded.
std::string url_of(const fs::path& rel) {
  static const char* kHex = "0123456789ABCDEF";
  std::string o;
  for (unsigned char c : rel.generic_string()) {
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~' || c == '/') {
      o += char(c);
    } else {
      o += '%';
      o += kHex[c >> 4];
      o += kHex[c & 15];
    }
  }
  return o;
}

std::string utc_now() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string fixed(double v, int digits) {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(digits);
  o << v;
  return o.str();
}

std::string stem_of(const Figure& f) { return f.name().toStdString(); }

}  // namespace

std::string file_stem(const std::string& name) {
  std::string o;
  for (unsigned char c : name)
    o += (std::isalnum(c) || c == '-' || c == '_' || c == '.') ? char(c) : '_';
  if (o.empty() || o[0] == '.') o.insert(o.begin(), '_');
  if (o.size() > kMaxStem) {
    // A file name has 255 bytes at most: keep the start, and a hash of the
    // whole name so that two long names stay apart.
    uint64_t h = 1469598103934665603ull;  // FNV-1a
    for (unsigned char c : name) h = (h ^ c) * 1099511628211ull;
    char tail[20];
    std::snprintf(tail, sizeof tail, "_%016llx", static_cast<unsigned long long>(h));
    o = o.substr(0, kMaxStem - 17) + tail;
  }
  return o;
}

namespace {

// What the tables part of a report wrote, for index.html to show.
struct WrittenTables {
  // Each city of a pooled run evaluated alone; city_rows point into it.
  std::vector<std::pair<std::string, EvaluatedRun>> cities;
  std::vector<TableRow> rows;
  std::vector<std::pair<std::string, std::vector<TableRow>>> city_rows;
  std::vector<std::pair<std::string, const MethodEvaluation*>> pairs;
  // The accept thresholds with a guaranteed FDR, or why there are none.
  bool has_decisions = false;
  DecideResult decisions;
  std::string decisions_note;
};

// The accept thresholds per method: on the calibration run when there is
// one, else on random halvings of the run's queries. A run too small to
// split has none, and says why.
void decide_for_report(const RunFile& run, const ReportOptions& opt, const JobContext& ctx,
                       const EvaluatedRun& evaluated, WrittenTables& t) {
  try {
    if (opt.calibration) {
      const EvaluatedRun cal = evaluate_run(*opt.calibration, opt.eval, ctx);
      t.decisions = decide(*opt.calibration, cal, run, evaluated, opt.decide);
    } else {
      t.decisions = decide_by_splits(evaluated, opt.decide);
    }
    t.has_decisions = true;
  } catch (const StunError& e) {
    if (opt.calibration) throw;  // a calibration run that does not fit is the user's to fix
    t.decisions_note = e.what();
  }
}

// Table I (three formats, and per city for a pooled run), metrics.json, the
// attribute correlations and the method pairs, each listed through `wrote`.
WrittenTables write_tables(const RunFile& run, const ReportOptions& opt, const JobContext& ctx,
                           const ReportFigures& built,
                           const std::function<void(const fs::path&)>& wrote) {
  WrittenTables t;
  for (const auto& [name, e] : built.evaluated.methods) t.rows.push_back({name, &e});
  write_text_atomically(opt.out / "table1.csv", format_table_csv(t.rows));
  wrote("table1.csv");
  write_text_atomically(opt.out / "table1.md", format_table_markdown(t.rows));
  wrote("table1.md");
  write_text_atomically(opt.out / "table1.tex", format_table_latex(t.rows));
  wrote("table1.tex");
  // A run pooled from several cities (MSLS): each city alone as well.
  t.cities = evaluate_cities(run, opt.eval, ctx);
  nlohmann::ordered_json metrics = built.evaluated.to_json();
  if (!t.cities.empty()) {
    nlohmann::ordered_json by_city = nlohmann::ordered_json::object();
    for (const auto& [city, e] : t.cities) {
      std::vector<TableRow> r;
      for (const auto& [name, m] : e.methods) r.push_back({name, &m});
      const std::string stem = "table1_" + file_stem(city);
      write_text_atomically(opt.out / (stem + ".csv"), format_table_csv(r));
      wrote(stem + ".csv");
      by_city[city] = e.to_json();
      t.city_rows.emplace_back(city, std::move(r));
    }
    metrics["cities"] = std::move(by_city);
  }
  write_metrics_json(opt.out / "metrics.json", metrics);
  wrote("metrics.json");
  decide_for_report(run, opt, ctx, built.evaluated, t);
  if (t.has_decisions) {
    write_text_atomically(opt.out / "decisions.json", json_text(t.decisions.to_json(), 2) + "\n");
    wrote("decisions.json");
  }
  // Spearman's rho of each uncertainty with each query attribute.
  if (!built.correlations.empty()) {
    write_text_atomically(opt.out / "attributes.csv",
                          attribute_correlations_csv(built.correlations));
    wrote("attributes.csv");
  }
  // Every pair of methods: the four top-1 outcomes and Spearman's rho.
  for (const auto& [name, e] : built.evaluated.methods) t.pairs.emplace_back(name, &e);
  if (t.pairs.size() >= 2) {
    write_text_atomically(opt.out / "versus.csv", method_comparisons_csv(t.pairs));
    wrote("versus.csv");
  }
  return t;
}

// Every figure as PNG, SVG and PDF under figures/; returns each figure with
// its path stem.
std::vector<std::pair<const Figure*, std::string>> write_figure_files(
    const ReportFigures& built, const ReportOptions& opt, const JobContext& ctx,
    const std::function<void(const fs::path&)>& wrote) {
  const int total = int(built.figures.size()) * 3;
  int done = 0;
  std::vector<std::pair<const Figure*, std::string>> shown;
  for (const auto& f : built.figures) {
    const std::string stem = stem_of(*f);
    const fs::path base = fs::path("figures") / stem;
    ctx.check_stop();
    export_png(*f, opt.out / (base.string() + ".png"), opt.dpi);
    wrote(base.string() + ".png");
    ctx.report("export", ++done, total);
    export_svg(*f, opt.out / (base.string() + ".svg"));
    wrote(base.string() + ".svg");
    ctx.report("export", ++done, total);
    export_pdf(*f, opt.out / (base.string() + ".pdf"));
    wrote(base.string() + ".pdf");
    ctx.report("export", ++done, total);
    shown.emplace_back(f.get(), base.string());
  }
  return shown;
}

// index.html's head with its style, the title and the run's description.
void html_head(std::ostringstream& h, const RunFile& run, const ReportOptions& opt,
               const ReportFigures& built) {
  const MetricsDatasetInfo& info = built.evaluated.info;
  h << "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
    << "<title>STUN report: " << html_text(info.name) << " (" << html_text(info.split)
    << ")</title>\n<style>\n"
    << "body{font-family:'DejaVu Sans',sans-serif;margin:2em auto;max-width:1100px;color:#282828}\n"
    << "table.metrics{border-collapse:collapse;margin:1em 0}"
       "table.metrics th,table.metrics td{padding:4px 10px;border-bottom:1px solid #ccc;"
       "text-align:right}table.metrics td:first-child{text-align:left}\n"
    << "dl.header{display:grid;grid-template-columns:max-content auto;gap:2px 16px}"
       "dl.header dt{font-weight:bold}dl.header dd{margin:0}\n"
    << "figure{margin:2em 0}figure img{max-width:100%;border:1px solid #eee}"
       "figcaption{font-size:90%}\n.note{background:#fff8e0;padding:6px 10px;"
       "border-left:4px solid #e6a000}\n</style>\n</head>\n<body>\n";
  h << "<h1>STUN report: " << html_text(info.name) << " (" << html_text(info.split)
    << ")</h1>\n<dl class=\"header\">\n";
  auto row = [&](const std::string& k, const std::string& v) {
    h << "<dt>" << html_text(k) << "</dt><dd>" << html_text(v) << "</dd>\n";
  };
  if (!opt.source.empty()) row("run file", opt.source);
  row("dataset", info.name.empty() ? "(unnamed)" : info.name);
  row("split", info.split.empty() ? "(none)" : info.split);
  row("radius", fixed(info.radius_m, 1) + " m");
  row("database images", std::to_string(run.dataset.num_db()));
  row("queries", std::to_string(info.num_queries) + " (" + std::to_string(info.num_evaluated) +
                     " evaluated, " + std::to_string(info.num_culled) +
                     " culled: no positive within the radius)");
  std::string names;
  for (const auto& [name, e] : built.evaluated.methods) names += (names.empty() ? "" : ", ") + name;
  row("methods", names);
  row("run created", run.created.empty() ? "(unknown)" : run.created);
  row("report date", utc_now());
  row("tool", std::string("stun-studio ") + STUN_VERSION +
                  (run.tool.empty() ? "" : " (run written by " + run.tool + ")"));
  h << "</dl>\n";
}

// Spearman's rho of each method's uncertainty with each query attribute.
void html_attributes(std::ostringstream& h, const AttributeCorrelations& corr) {
  h << "<h2>Uncertainty and the query attributes</h2>\n<p>Spearman's rho between each "
       "method's per-query uncertainty and each attribute (&gt; 0: more uncertain where the "
       "attribute is larger or the level holds). Also as <a href=\"attributes.csv\">CSV</a>."
       "</p>\n<table class=\"metrics\">\n<tr><th>attribute</th><th>queries</th>";
  for (const auto& r : corr.rows) h << "<th>" << html_text(r.method) << "</th>";
  h << "</tr>\n";
  for (size_t i = 0; i < corr.attributes.size(); ++i) {
    h << "<tr><td>" << html_text(corr.attributes[i]) << "</td><td>" << corr.counts[i] << "</td>";
    for (const auto& r : corr.rows) {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%+.3f", r.rho[i]);
      h << "<td>" << (std::isfinite(r.rho[i]) ? buf : "-") << "</td>";
    }
    h << "</tr>\n";
  }
  h << "</table>\n";
}

// The first method against each other: where one is right and the other not.
void html_versus(std::ostringstream& h,
                 const std::vector<std::pair<std::string, const MethodEvaluation*>>& pairs) {
  const auto& [first, fe] = pairs.front();
  h << "<h2>Method against method</h2>\n<p>" << html_text(first)
    << " against each other method: the evaluated queries by the two top-1 outcomes, and "
       "Spearman's rho of the two uncertainties. Every pair in <a href=\"versus.csv\">CSV</a>."
       "</p>\n<table class=\"metrics\">\n<tr><th>against</th><th>both right</th><th>"
    << html_text(first) << " only</th><th>other only</th><th>both wrong</th><th>rho</th></tr>\n";
  for (size_t i = 1; i < pairs.size(); ++i) {
    MethodComparison c;
    try {
      c = compare_methods(*fe, *pairs[i].second);
    } catch (const StunError&) {
      continue;
    }
    h << "<tr><td>" << html_text(pairs[i].first) << "</td>";
    for (int64_t n : c.counts) h << "<td>" << n << "</td>";
    char buf[32] = "-";
    if (c.both_uncertain && std::isfinite(c.rho)) std::snprintf(buf, sizeof buf, "%+.3f", c.rho);
    h << "<td>" << buf << "</td></tr>\n";
  }
  h << "</table>\n";
}

// The accept thresholds: per method and rule, what is accepted and how often wrongly.
void html_decisions(std::ostringstream& h, const WrittenTables& t, const ReportOptions& opt) {
  h << "<h2>Accepting matches with a guaranteed error rate</h2>\n";
  if (!t.has_decisions) {
    h << "<p class=\"note\">No accept thresholds: " << html_text(t.decisions_note) << "</p>\n";
    return;
  }
  const DecideResult& d = t.decisions;
  char buf[256];
  std::snprintf(buf, sizeof buf, "%.3g", d.options.alpha);
  h << "<p>Which top-1 matches to accept so that the false discovery rate (wrong matches among "
       "the accepted) is at most &alpha; = "
    << buf << ": <b>conformal</b> selection (Jin and Cand&egrave;s, JMLR 2023; expected FDR "
    << "at most &alpha;) and one <b>fixed threshold</b> (learn-then-test with Clopper-Pearson "
       "bounds; FDR at most &alpha; with probability ";
  std::snprintf(buf, sizeof buf, "%.3g", 1.0 - d.options.delta);
  h << buf << "). Calibrated on ";
  if (d.split) {
    h << d.options.repeats << " random halvings of this run's queries (seed " << d.options.seed
      << "; means, sd in brackets)";
  } else {
    h << "<code>" << html_text(opt.calibration_source) << "</code>";
  }
  h << ". Every number in <a href=\"decisions.json\">decisions.json</a>.</p>\n"
    << "<table class=\"metrics\">\n<tr><th>method</th><th>rule</th><th>threshold</th>"
       "<th>accepted</th><th>realized FDR</th><th>power</th></tr>\n";
  auto cell = [&](double v, double sd) {
    char b[64];
    if (d.split && d.options.repeats > 1)
      std::snprintf(b, sizeof b, "%.3f (%.3f)", v, sd);
    else
      std::snprintf(b, sizeof b, "%.3f", v);
    return std::string(b);
  };
  for (const auto& m : d.methods) {
    for (const RuleSummary* s : {&m.conformal, &m.fixed}) {
      char th[32] = "none";
      if (s->runs_with_threshold > 0) std::snprintf(th, sizeof th, "%.4g", s->threshold);
      h << "<tr><td>" << (s == &m.conformal ? html_text(m.method) + (m.by_distance ? "*" : "") : "")
        << "</td><td>" << to_string(s->rule) << "</td><td>" << th << "</td><td>"
        << cell(s->accepted_fraction, s->accepted_fraction_sd) << "</td><td>"
        << cell(s->realized_fdr, s->realized_fdr_sd) << "</td><td>" << cell(s->power, s->power_sd)
        << "</td></tr>\n";
    }
  }
  h << "</table>\n<p class=\"table-note\">* no uncertainty: the score is the stored top-1 "
       "distance. &ldquo;none&rdquo;: no threshold passes the bound on these calibration "
       "queries (too few of them, or a score that separates right from wrong too weakly).</p>\n";
}

// index.html: header, table, notes, figures, missing images.
std::string index_html(const RunFile& run, const ReportOptions& opt, const ReportFigures& built,
                       const ReportSummary& summary, const WrittenTables& t,
                       const std::vector<std::pair<const Figure*, std::string>>& shown) {
  std::ostringstream h;
  html_head(h, run, opt, built);
  h << "<h2>Table I</h2>\n" << format_table_html(t.rows);
  h << "<p>Also as <a href=\"table1.csv\">CSV</a>, <a href=\"table1.md\">Markdown</a>, "
       "<a href=\"table1.tex\">LaTeX</a> (booktabs); every number in "
       "<a href=\"metrics.json\">metrics.json</a>.</p>\n";
  for (const auto& n : summary.notes) h << "<p class=\"note\">" << html_text(n) << "</p>\n";
  if (!t.city_rows.empty()) {
    h << "<h2>Each city alone</h2>\n<p>Table I above pools the cities; each query is ranked "
         "within its own city.</p>\n";
    for (const auto& [city, r] : t.city_rows) {
      h << "<h3>" << html_text(city) << "</h3>\n"
        << format_table_html(r) << "<p>As <a href=\""
        << url_of("table1_" + file_stem(city) + ".csv") << "\">CSV</a>.</p>\n";
    }
  }
  if (!built.correlations.empty()) html_attributes(h, built.correlations);
  if (t.pairs.size() >= 2) html_versus(h, t.pairs);
  html_decisions(h, t, opt);
  h << "<h2>Figures</h2>\n";
  for (const auto& [f, base] : shown) {
    const std::string title = f->title().isEmpty() ? stem_of(*f) : f->title().toStdString();
    h << "<figure id=\"" << html_text(stem_of(*f)) << "\">\n<img src=\"" << url_of(base + ".png")
      << "\" alt=\"" << html_text(title) << "\">\n<figcaption>" << html_text(title)
      << " &mdash; <a href=\"" << url_of(base + ".svg") << "\">SVG</a>, <a href=\""
      << url_of(base + ".pdf") << "\">PDF</a></figcaption>\n</figure>\n";
  }
  if (!summary.missing_images.empty()) {
    h << "<h2>Missing images</h2>\n<p>" << summary.missing_images.size()
      << " image(s) could not be read; the galleries show a marked placeholder for them.</p>\n"
         "<ul class=\"missing\">\n";
    for (const auto& p : summary.missing_images)
      h << "<li><code>" << html_text(p) << "</code></li>\n";
    h << "</ul>\n";
  }
  h << "</body>\n</html>\n";
  return h.str();
}

// Every file of the report into opt.out, each listed in summary.files as it
// is written.
void write_report_files(const RunFile& run, const ReportOptions& opt, const JobContext& ctx,
                        ReportFigures& built, ReportSummary& summary) {
  const std::function<void(const fs::path&)> wrote = [&](const fs::path& rel) {
    summary.files.push_back(rel);
  };
  const WrittenTables tables = write_tables(run, opt, ctx, built, wrote);
  const auto shown = write_figure_files(built, opt, ctx, wrote);
  write_text_atomically(opt.out / "index.html",
                        index_html(run, opt, built, summary, tables, shown));
  wrote("index.html");
}

// The regular files under `dir` (relative), to tell a report's new files
// from the ones that were there before.
std::set<fs::path> files_under(const fs::path& dir) {
  std::set<fs::path> out;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return out;
  for (auto it = fs::recursive_directory_iterator(dir, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (it->is_regular_file(ec)) out.insert(fs::relative(it->path(), dir, ec));
  }
  return out;
}

}  // namespace

ReportSummary write_report(const RunFile& run, const ReportOptions& opt, const JobContext& ctx) {
  if (opt.out.empty()) throw StunError("no output folder given for the report");
  // The folder owns one report: another command's output or files of a
  // report's names with no record are refused first (unless opt.force).
  OutputFolder folder(
      opt.out,
      {"stun report",
       opt.source,
       {"index.html", "table1.csv", "table1.md", "table1.tex", "table1_*.csv", "metrics.json",
        "decisions.json", "attributes.csv", "versus.csv", "figures/*"}},
      opt.force);
  // Everything that can fail on the run (no method, an unknown metric)
  // fails here, before the folder exists.
  ReportFigures built = build_report_figures(run, opt, ctx);
  std::error_code ec;
  const bool out_existed = fs::exists(opt.out, ec);
  const bool figures_existed = fs::exists(opt.out / "figures", ec);
  const std::set<fs::path> before = files_under(opt.out);
  folder.begin();
  fs::create_directories(opt.out / "figures", ec);
  if (ec) throw StunError(opt.out.string() + ": cannot create the report folder: " + ec.message());
  // What a killed report left half-written goes first.
  remove_stale_temporaries(opt.out);
  remove_stale_temporaries(opt.out / "figures");
  ReportSummary summary;
  summary.notes = built.notes;
  summary.missing_images = built.missing_images;
  summary.num_figures = int(built.figures.size());
  try {
    write_report_files(run, opt, ctx, built, summary);
  } catch (...) {
    // No half report: the files this call added go again (files it replaced
    // were replaced whole, atomically), and the folders it made when empty.
    for (const fs::path& rel : files_under(opt.out))
      if (!before.count(rel)) fs::remove(opt.out / rel, ec);
    if (!figures_existed) fs::remove(opt.out / "figures", ec);
    if (!out_existed) fs::remove(opt.out, ec);
    throw;
  }
  // The previous report's files this one did not write go; this one is recorded.
  folder.commit(summary.files);
  return summary;
}

}  // namespace stun::ui
