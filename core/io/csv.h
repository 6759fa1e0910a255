#pragma once
// Reading the comma-separated tables peers ship (MSLS's raw.csv,
// postprocessed.csv and seq_info.csv as pandas writes them, the synthetic
// city's query tables): RFC 4180 quoting, CRLF or LF, a header row, and
// errors that name the file, the line and the column.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace stun {

struct CsvTable {
  std::string file;  // for messages
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;  // each as long as the header
  std::vector<int64_t> line;                   // the file line each row starts on

  size_t num_rows() const { return rows.size(); }
  std::optional<size_t> find(const std::string& column) const;
  // The column's index; throws StunError "<file>: no column 'x' (it has: ...)".
  size_t column(const std::string& column) const;
  // The cell parsed as a number; throws naming file, line and column. An
  // empty cell is NaN when `empty_is_nan`, else an error.
  double number(size_t row, size_t column, bool empty_is_nan = false) const;
  // True/False as pandas writes booleans (also true/false, 1/0).
  bool boolean(size_t row, size_t column) const;
  // "<file>:<line>: column '<name>'" for messages about one cell.
  std::string where(size_t row, size_t column) const;
};

// Reads the whole file. Throws StunError naming the file when it cannot be
// opened, is empty, has an unterminated quote, or a row whose cell count
// differs from the header's (named by its line).
CsvTable read_csv(const std::filesystem::path& path);

// Parses text held in memory; `name` is used in messages.
CsvTable parse_csv(const std::string& text, const std::string& name);

}  // namespace stun
