#pragma once
// Comma-separated tables (RFC 4180 quoting; cells trimmed of surrounding spaces, as OpenFace
// writes ", " between cells): the evaluation's pair lists, prediction and label tables.
#include <cstdint>
#include <string>
#include <vector>

namespace auface::io {

struct CsvTable {
  std::string path;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;  // each padded or checked to header.size()
  std::vector<int64_t> lines;                  // the file line of each row, for messages
  int column(const std::string& name) const;   // -1 when absent (exact, case-sensitive)
  std::string where(size_t row) const;         // "'path' line N"
};

// Throws InputError naming the file and line for a missing file, a file over max_bytes, an
// unterminated quote or a row with more cells than the header.
CsvTable read_csv(const std::string& path, int64_t max_bytes = int64_t(1) << 30);

// A cell quoted when it holds a comma, quote or line break.
std::string csv_cell(const std::string& s);

}  // namespace auface::io
