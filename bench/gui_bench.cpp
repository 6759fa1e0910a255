// The desktop application on a Pittsburgh30k-sized run (10,000 database
// images, 7,000 queries, D = 2048; the random generator of
// core/eval/random_benchmark.h, as `stun demo` uses): time from "file
// chosen" to the window showing the overview, and how fast re-binning the
// reliability diagram, sorting the query browser, filtering to a bin and
// stepping through queries respond (targets: < 3 s and < 100 ms), and how
// fast the database browser opens and the second method switches (< 100 ms),
// and the peak resident memory from "file chosen" on (target < 1.5 GB at
// Pittsburgh250k size).
//
//   bench_gui [RUN.h5] [--db N] [--queries N] [--dim D] [--sigma-dim Ds]
//
// Without RUN.h5 the run is generated into a temporary folder; a RUN.h5 that
// does not exist yet is generated there and kept, for the next bench_gui or
// `stun report`. The size defaults to Pittsburgh30k's (10,000 x 7,000 x
// 2,048, Ds = D); Pittsburgh250k's is --db 250000 --queries 8000. Runs under
// the offscreen platform unless a display is given.

#include <QApplication>
#include <QDockWidget>
#include <QElapsedTimer>
#include <QEventLoop>
#include <QTabWidget>
#include <QTableView>
#include <QTemporaryDir>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "core/eval/positives.h"
#include "core/eval/random_benchmark.h"
#include "core/io/run_file.h"
#include "core/jobs/evaluate_run.h"
#include "core/util/memory.h"
#include "ui/gui/database_view.h"
#include "ui/gui/figure_view.h"
#include "ui/gui/main_window.h"
#include "ui/gui/message.h"
#include "ui/gui/pair_view.h"
#include "ui/gui/query_model.h"
#include "ui/gui/reliability_view.h"
#include "ui/gui/session.h"

namespace fs = std::filesystem;
using namespace stun;

namespace {

// The run `stun demo` builds, with one method with a variance and one without.
void write_random_run(const fs::path& path, const RandomBenchmarkSpec& spec) {
  RandomBenchmark b = make_random_benchmark(spec);
  PlaceDataset d;
  d.name = "random-city";
  d.split = "test";
  d.utm_db = b.utm_db;
  d.utm_q = b.utm_q;
  d.db_images.assign(size_t(spec.num_db), "");
  d.q_images.assign(size_t(spec.num_queries), "");
  std::vector<MethodDescriptors> methods;
  methods.push_back({"deterministic", "external", b.db_mu, b.q_mu, MatrixF(), MatrixF()});
  methods.insert(methods.begin(),
                 MethodDescriptors{"noisy-views", "external", std::move(b.db_mu), std::move(b.q_mu),
                                   std::move(b.db_sigma_sq), std::move(b.q_sigma_sq)});
  write_run_file(path, build_run(d, std::move(methods), 10.0, 10));
}

double ms(const QElapsedTimer& t) { return double(t.nsecsElapsed()) / 1e6; }

// The best of `reps` timings of f(), in milliseconds.
template <class F>
double time_ms(F&& f, int reps = 3) {
  double best = 1e300;
  for (int i = 0; i < reps; ++i) {
    QElapsedTimer t;
    t.start();
    f();
    best = std::min(best, ms(t));
  }
  return best;
}

// The command line: the run file (empty: one in the temporary folder) and a generated run's size.
struct Options {
  fs::path run_path;
  RandomBenchmarkSpec spec;  // 10,000 x 7,000, D = 2048, Ds = D
};

// Reads RUN.h5 and the size options into `opt`; false (reported) on an unknown argument.
bool parse_options(int argc, char** argv, Options& opt) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> int64_t {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "bench_gui: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return std::stoll(argv[++i]);
    };
    if (a == "--db")
      opt.spec.num_db = value();
    else if (a == "--queries")
      opt.spec.num_queries = value();
    else if (a == "--dim")
      opt.spec.dim = value();
    else if (a == "--sigma-dim")
      opt.spec.sigma_dim = value();
    else if (!a.empty() && a[0] != '-' && opt.run_path.empty())
      opt.run_path = a;
    else {
      std::fprintf(stderr, "bench_gui: unknown argument %s\n", a.c_str());
      return false;
    }
  }
  return true;
}

// Generates the random run into `run_path` unless that file exists, reporting time and size.
void generate_run_if_missing(const fs::path& run_path, const RandomBenchmarkSpec& spec) {
  if (!fs::exists(run_path)) {
    QElapsedTimer t;
    t.start();
    std::printf("generating a random %lld x %lld, D = %lld run (kNN included)...\n",
                (long long)spec.num_db, (long long)spec.num_queries, (long long)spec.dim);
    std::fflush(stdout);
    write_random_run(run_path, spec);
    std::printf("  written in %.1f s: %s (%.0f MB)\n", ms(t) / 1000.0, run_path.c_str(),
                double(fs::file_size(run_path)) / 1e6);
  }
}

// Opens the run in `w`, timing it until the overview is drawn (into `shown`); false if it fails.
bool time_open(ui::MainWindow& w, const fs::path& run_path, QPixmap& shown, double& open_ms) {
  // File chosen -> overview on screen (loading + evaluation on the worker).
  QElapsedTimer open;
  open.start();
  QEventLoop loop;
  bool ok = false;
  QObject::connect(&w, &ui::MainWindow::session_loaded, &loop, [&] {
    ok = true;
    loop.quit();
  });
  QObject::connect(&w, &ui::MainWindow::load_failed, &loop, &QEventLoop::quit);
  w.open_file(QString::fromStdString(run_path.string()));
  loop.exec();
  if (!ok) {
    std::fprintf(stderr, "bench_gui: could not open %s\n", run_path.c_str());
    return false;
  }
  w.tabs()->setCurrentIndex(0);
  shown = w.grab();  // the overview, rendered
  open_ms = ms(open);
  return true;
}

// Prints the run's size, the opening time and the resident memory after opening.
void print_opening(const ui::Session& s, double open_ms) {
  std::printf("\nrun: %lld database images, %lld queries, D = %lld, %zu methods\n",
              (long long)s.run.dataset.num_db(), (long long)s.run.dataset.num_queries(),
              (long long)s.run.methods.front().dim, s.methods.size());
  std::printf("open (file chosen -> overview shown): %8.1f ms   (target < 3000 ms)\n", open_ms);
  std::printf("resident memory after opening:       %8.0f MB   (peak %.0f MB, target < 1500 MB)\n",
              double(current_rss_bytes()) / 1e6, double(peak_rss_bytes()) / 1e6);
}

// Times re-binning the reliability diagram and switching its binning, and prints both.
void time_rebinning(ui::ReliabilityView* rv) {
  int bins = 10;
  const double rebin = time_ms([&] {
    bins = bins == 20 ? 10 : 20;
    rv->set_num_bins(bins);
    (void)rv->view()->grab();
  });
  const double variant = time_ms([&] {
    rv->set_binning(rv->binning() == BinningKind::Zoomed ? BinningKind::EqualMass
                                                         : BinningKind::Zoomed);
    (void)rv->view()->grab();
  });
  std::printf("re-bin 10 <-> 20 bins (rebuild + draw):  %8.1f ms   (target < 100 ms)\n", rebin);
  std::printf("zoomed <-> equal-mass (rebuild + draw):  %8.1f ms   (target < 100 ms)\n", variant);
}

// Times sorting the query browser, filtering it to a bin and stepping through queries.
void time_query_browser(ui::MainWindow& w, ui::ReliabilityView* rv, QTableView* table,
                        const ui::Session& s) {
  for (const auto& [name, col] : {std::pair<const char*, int>{"uncertainty", 2},
                                  {"distance", 3},
                                  {"metres to top-1", 4},
                                  {"query", 0}}) {
    bool desc = false;
    const double t = time_ms([&] {
      desc = !desc;
      table->sortByColumn(col, desc ? Qt::DescendingOrder : Qt::AscendingOrder);
      (void)table->grab();
    });
    std::printf("sort %lld rows by %-16s (+ draw): %8.1f ms   (target < 100 ms)\n",
                (long long)s.run.dataset.num_queries(), name, t);
  }
  const double filter = time_ms([&] {
    rv->select_bin(0, 4);
    (void)table->grab();
  });
  std::printf("click a bin -> browser filtered:         %8.1f ms   (target < 100 ms)\n", filter);
  w.clear_filter();
  // Stepping through the list: the pair view rebuilds; images load off the
  // GUI thread (this run has none, so placeholders).
  const double step = time_ms(
      [&] {
        for (int i = 0; i < 100; ++i) w.set_current_query(i);
        (void)w.view_as<ui::PairView>("pair_view")->grab();
      },
      1);
  std::printf("select 100 consecutive queries:          %8.1f ms   (%.2f ms per query)\n", step,
              step / 100.0);
}

// Times raising and rebuilding the database browser and its parts, then raises the query browser.
void time_database_browser(ui::MainWindow& w, const ui::Session& s) {
  // The database browser: raising its dock (it shares the query browser's
  // place) and drawing it; rebuilding it for a method (the per-image counts
  // over 10,000 images, the table and the hubness chart).
  ui::DatabaseView* db = w.view_as<ui::DatabaseView>("database_browser");
  auto* db_dock = qobject_cast<QDockWidget*>(db->parentWidget());
  auto* q_dock = qobject_cast<QDockWidget*>(w.browser()->parentWidget()->parentWidget());
  double db_open = 1e300;
  for (int i = 0; i < 3; ++i) {
    q_dock->raise();
    QCoreApplication::processEvents();
    QElapsedTimer t;
    t.start();
    db_dock->raise();
    (void)db->grab();
    db_open = std::min(db_open, ms(t));
  }
  std::printf("open the database browser (+ draw):      %8.1f ms   (target < 100 ms)\n", db_open);
  const double db_rebuild = time_ms([&] {
    db->set_method(&s, w.method(), w.view_as<ui::PairView>("pair_view")->k());
    (void)db->grab();
  });
  std::printf("database browser for a method (+ draw):  %8.1f ms   (target < 100 ms)\n",
              db_rebuild);
  // Of which the sort of every database image by its top-1 count.
  int db_order = 0;
  const double db_sort = time_ms([&] {
    db->table()->sortByColumn(1, db_order++ % 2 == 0 ? Qt::AscendingOrder : Qt::DescendingOrder);
  });
  std::printf("  of which sorting its %lld rows by top-1 count: %.1f ms\n",
              static_cast<long long>(s.run.dataset.num_db()), db_sort);
  // What the first visit adds, once per run (Session::db_nearest_query_m).
  const double nearest =
      time_ms([&] { (void)nearest_metres(s.run.dataset.utm_db, s.run.dataset.utm_q); }, 3);
  std::printf("  + nearest query of every database image, once per run: %.1f ms\n", nearest);
  q_dock->raise();
}

// Times switching the second method (on the Versus tab) and filtering on the two outcomes.
void time_second_method(ui::MainWindow& w, QTableView* table, const ui::Session& s) {
  // Method against method: switching the second method rebuilds the
  // comparison, the browser's columns, the pair view's row and the Versus
  // scatter (drawn, on its tab).
  int versus_tab = -1;
  for (int i = 0; i < w.tabs()->count(); ++i)
    if (w.tabs()->tabText(i) == "Versus") versus_tab = i;
  w.tabs()->setCurrentIndex(versus_tab);
  std::vector<int> others;
  for (int i = 0; i < int(s.methods.size()); ++i)
    if (i != w.method() && s.methods[size_t(i)].eval->has_uncertainty) others.push_back(i);
  if (others.empty()) {
    std::printf("switch the second method: needs a second method with an uncertainty\n");
  } else {
    size_t next = 0;
    const double second = time_ms([&] {
      w.set_second_method(others[next++ % others.size()]);
      (void)w.grab();
    });
    std::printf(
        "switch the second method (+ draw all):   %8.1f ms   (target < 100 ms, %zu methods)\n",
        second, others.size());
    int g = 0;
    const double agree = time_ms([&] {
      w.set_agreement_filter(g++ % 4);
      (void)table->grab();
    });
    std::printf("filter on the two top-1 outcomes:        %8.1f ms   (target < 100 ms)\n", agree);
    w.set_agreement_filter(-1);
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (!std::getenv("QT_QPA_PLATFORM") && !std::getenv("DISPLAY"))
    setenv("QT_QPA_PLATFORM", "offscreen", 1);
  QTemporaryDir tmp;
  qputenv("XDG_CONFIG_HOME", tmp.path().toUtf8());  // leave the user's settings alone
  QApplication app(argc, argv);
  ui::set_message_hook([](ui::MessageKind, const QString& title, const QString& text) {
    std::fprintf(stderr, "message: %s: %s\n", qPrintable(title), qPrintable(text));
  });

  Options opt;
  if (!parse_options(argc, argv, opt)) return 2;
  if (opt.run_path.empty()) opt.run_path = fs::path(tmp.path().toStdString()) / "random_run.h5";
  generate_run_if_missing(opt.run_path, opt.spec);
  // From here on the peak is the application's (the generator's is gone).
  reset_peak_rss();

  ui::MainWindow w;
  w.resize(1400, 900);
  w.show();
  QCoreApplication::sendPostedEvents();

  QPixmap shown;  // the overview as first drawn, kept to the end
  double open_ms = 0;
  if (!time_open(w, opt.run_path, shown, open_ms)) return 1;
  const ui::Session& s = *w.session();
  print_opening(s, open_ms);

  ui::ReliabilityView* rv = w.view_as<ui::ReliabilityView>("reliability");
  w.tabs()->setCurrentIndex(1);
  time_rebinning(rv);
  QTableView* table = w.browser();
  time_query_browser(w, rv, table, s);
  time_database_browser(w, s);
  time_second_method(w, table, s);
  std::printf("peak resident memory from file chosen: %.0f MB   (target < 1500 MB)\n",
              double(peak_rss_bytes()) / 1e6);
  (void)shown;
  return 0;
}
