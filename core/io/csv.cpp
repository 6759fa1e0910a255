#include "core/io/csv.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "core/util/error.h"

namespace stun {
namespace fs = std::filesystem;

std::optional<size_t> CsvTable::find(const std::string& name) const {
  for (size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return i;
  return std::nullopt;
}

size_t CsvTable::column(const std::string& name) const {
  if (auto i = find(name)) return *i;
  std::string have;
  for (const auto& h : header) {
    if (h.empty()) continue;
    have += (have.empty() ? "" : ", ") + h;
  }
  throw StunError(file + ": no column '" + name + "' (it has: " + have + ")");
}

std::string CsvTable::where(size_t row, size_t col) const {
  return file + ":" + std::to_string(line.at(row)) + ": column '" + header.at(col) + "'";
}

double CsvTable::number(size_t row, size_t col, bool empty_is_nan) const {
  const std::string& cell = rows.at(row).at(col);
  if (cell.empty()) {
    if (empty_is_nan) return std::nan("");
    throw StunError(where(row, col) + " is empty, expected a number");
  }
  const char* begin = cell.c_str();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(begin, &end);
  if (end == begin || *end != '\0' || (errno == ERANGE && std::isinf(v))) {
    throw StunError(where(row, col) + " is '" + cell + "', expected a number");
  }
  return v;
}

bool CsvTable::boolean(size_t row, size_t col) const {
  const std::string& c = rows.at(row).at(col);
  if (c == "True" || c == "true" || c == "TRUE" || c == "1" || c == "1.0") return true;
  if (c == "False" || c == "false" || c == "FALSE" || c == "0" || c == "0.0") return false;
  throw StunError(where(row, col) + " is '" + c + "', expected True or False");
}

CsvTable parse_csv(const std::string& text, const std::string& name) {
  CsvTable t;
  t.file = name;
  std::vector<std::string> record;
  std::string cell;
  bool quoted = false, in_record = false;
  int64_t line_no = 1, record_line = 1;
  size_t i = 0;
  // The header fixes the row width; later records must match it.
  auto end_record = [&]() {
    record.push_back(std::move(cell));
    cell.clear();
    const bool blank = record.size() == 1 && record[0].empty();
    if (!blank) {
      if (t.header.empty()) {
        t.header = std::move(record);
      } else if (record.size() != t.header.size()) {
        throw StunError(name + ":" + std::to_string(record_line) + ": has " +
                        std::to_string(record.size()) + " cells, the header has " +
                        std::to_string(t.header.size()));
      } else {
        t.rows.push_back(std::move(record));
        t.line.push_back(record_line);
      }
    }
    record.clear();
    in_record = false;
  };
  if (text.size() >= 3 && text.compare(0, 3, "\xEF\xBB\xBF") == 0) i = 3;  // UTF-8 BOM
  for (; i < text.size(); ++i) {
    const char c = text[i];
    if (!in_record) {
      in_record = true;
      record_line = line_no;
    }
    if (quoted) {
      if (c == '"') {
        if (i + 1 < text.size() && text[i + 1] == '"') {
          cell += '"';
          ++i;
        } else {
          quoted = false;
        }
      } else {
        if (c == '\n') ++line_no;
        cell += c;
      }
      continue;
    }
    if (c == '"' && cell.empty()) {
      quoted = true;
    } else if (c == ',') {
      record.push_back(std::move(cell));
      cell.clear();
    } else if (c == '\n' || c == '\r') {
      if (c == '\r' && i + 1 < text.size() && text[i + 1] == '\n') ++i;
      end_record();
      ++line_no;
    } else {
      cell += c;
    }
  }
  if (quoted) {
    throw StunError(name + ":" + std::to_string(record_line) +
                    ": a quoted cell is not closed before the end of the file");
  }
  if (in_record) end_record();
  if (t.header.empty()) throw StunError(name + ": empty file (no header row)");
  return t;
}

CsvTable read_csv(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw StunError(path.string() + ": cannot open the file");
  std::ostringstream buf;
  buf << in.rdbuf();
  if (in.bad()) throw StunError(path.string() + ": cannot read the file");
  return parse_csv(buf.str(), path.string());
}

}  // namespace stun
