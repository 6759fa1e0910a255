#pragma once
// The overview: what the run file holds (dataset, split, radius, counts,
// methods) and Table I for every method, copyable as CSV, Markdown or LaTeX.

#include <QString>
#include <QStringList>
#include <QWidget>

#include <cstddef>
#include <filesystem>
#include <vector>

#include "core/eval/recognition.h"
#include "ui/gui/view.h"

QT_BEGIN_NAMESPACE
class QLabel;
class QTableWidget;
QT_END_NAMESPACE

namespace stun::ui {

struct Session;

class OverviewView : public QWidget, public View {
  Q_OBJECT
 public:
  explicit OverviewView(QWidget* parent = nullptr);
  // View: the open session, in a scrolling tab (a pooled run's cities and
  // the attribute correlations can make it taller than the window).
  QString name() const override { return "overview"; }
  QString title() const override { return tr("Overview"); }
  Place place() const override { return Place::ScrollTab; }
  QWidget* widget() override { return this; }
  void attach(const ViewContext& context) override;

  void set_session(const Session* session);
  // Table I in one of "csv", "markdown", "latex" (also put on the clipboard
  // by the buttons).
  QString table_as(const QString& format) const;
  QTableWidget* table() const { return table_; }
  // A pooled run's cities, each evaluated alone (rows city x method; hidden
  // for other runs), and Spearman's rho of each uncertainty with each query
  // attribute (hidden without attributes).
  QTableWidget* cities_table() const { return cities_; }
  QTableWidget* attributes_table() const { return attributes_; }
  // The notes under the table: each method's notes and training warnings.
  QString notes_text() const;
  // Writes Table I to `path` (atomically); the format follows the extension:
  // .csv, .md or .tex. Throws StunError on another extension or a failed write.
  void save_table(const std::filesystem::path& path) const;

 private:
  void fill_breakdowns();
  // Fills the header above Table I: file, dataset, counts, radius, methods, writer.
  void fill_header();
  // Sets Table I's columns and one row per method, adding the rows' notes to `notes`.
  void fill_table(QStringList& notes);
  // Fills Table I's row of method `r` and adds its notes (and whether it ranks by distance).
  void fill_method_row(size_t r, const std::vector<MetricSpec>& metrics, QStringList& notes,
                       bool& any_by_distance);
  // Adds the run's notes under the table: derived methods, derivation notes, missing images.
  void append_run_notes(QStringList& notes);

  const Session* session_ = nullptr;
  QLabel* header_;
  QTableWidget* table_;
  QLabel* notes_;
  QLabel* cities_label_;
  QTableWidget* cities_;
  QLabel* attributes_label_;
  QTableWidget* attributes_;
};

}  // namespace stun::ui
