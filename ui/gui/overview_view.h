#pragma once
// The overview: what the run file holds (dataset, split, radius, counts,
// methods) and Table I for every method, copyable as CSV, Markdown or LaTeX.

#include <QString>
#include <QWidget>

#include <filesystem>

QT_BEGIN_NAMESPACE
class QLabel;
class QTableWidget;
QT_END_NAMESPACE

namespace stun::ui {

struct Session;

class OverviewView : public QWidget {
  Q_OBJECT
 public:
  explicit OverviewView(QWidget* parent = nullptr);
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
