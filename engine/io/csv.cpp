#include "io/csv.h"

#include <filesystem>
#include <fstream>
#include <sstream>

#include "error.h"
#include "io/atomic_file.h"

namespace auface::io {

namespace {

std::string trim(const std::string& s) {
  const size_t b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const size_t e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

}  // namespace

int CsvTable::column(const std::string& name) const {
  for (size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return int(i);
  return -1;
}

std::string CsvTable::where(size_t row) const { return "'" + path + "' line " + std::to_string(lines[row]); }

CsvTable read_csv(const std::string& path, int64_t max_bytes) {
  const std::string text = read_text_file(path, max_bytes, "table");

  CsvTable t;
  t.path = path;
  std::vector<std::string> row;
  std::string cell;
  bool quoted = false, was_quoted = false, any = false;
  int64_t line = 1, row_line = 1;
  auto end_cell = [&] {
    row.push_back(was_quoted ? cell : trim(cell));
    cell.clear();
    was_quoted = false;
  };
  auto end_row = [&] {
    end_cell();
    const bool blank = row.size() == 1 && row[0].empty();
    if (!blank) {
      if (t.header.empty() && t.rows.empty() && t.lines.empty()) {
        t.header = row;
      } else {
        if (row.size() > t.header.size())
          throw InputError("'" + path + "' line " + std::to_string(row_line) + " has " + std::to_string(row.size()) +
                           " cells; the header has " + std::to_string(t.header.size()));
        row.resize(t.header.size());
        t.rows.push_back(row);
        t.lines.push_back(row_line);
      }
    }
    row.clear();
    any = false;
  };
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (quoted) {
      if (c == '"') {
        if (i + 1 < text.size() && text[i + 1] == '"') {
          cell += '"';
          ++i;
        } else {
          quoted = false;
        }
      } else {
        if (c == '\n') ++line;
        cell += c;
      }
      continue;
    }
    if (!any) row_line = line;
    any = true;
    if (c == '"' && trim(cell).empty()) {
      quoted = was_quoted = true;
      cell.clear();
    } else if (c == ',') {
      end_cell();
    } else if (c == '\n') {
      end_row();
      ++line;
    } else if (!was_quoted) {
      cell += c;
    } else if (c != ' ' && c != '\t' && c != '\r') {
      throw InputError("'" + path + "' line " + std::to_string(line) + ": text after a closing quote");
    }
  }
  if (quoted) throw InputError("'" + path + "' line " + std::to_string(row_line) + ": a quote is never closed");
  if (any) end_row();
  if (t.header.empty()) throw InputError("'" + path + "' is empty (expected a header row)");
  return t;
}

std::string csv_cell(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

}  // namespace auface::io
