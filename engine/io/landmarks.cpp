#include "io/landmarks.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "error.h"
#include "io/atomic_file.h"

namespace auface::io {

std::vector<float> read_landmarks(const std::string& path, int expect) {
  std::istringstream in(read_text_file(path, kMaxSmallText, "landmark file"));
  std::vector<float> xy;
  std::string line;
  int lineno = 0;
  bool in_braces = false, pts = false;
  while (std::getline(in, line)) {
    ++lineno;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    const std::string t = line.substr(first);
    if (t.rfind("version", 0) == 0 || t.rfind("n_points", 0) == 0) {
      pts = true;
      continue;
    }
    if (t[0] == '{') {
      in_braces = true;
      continue;
    }
    if (t[0] == '}') break;
    if (pts && !in_braces) throw InputError("'" + path + "' line " + std::to_string(lineno) + ": expected '{'");
    std::istringstream ss(t);
    double x, y;
    if (!(ss >> x >> y) || !std::isfinite(x) || !std::isfinite(y))
      throw InputError("'" + path + "' line " + std::to_string(lineno) + ": expected two numbers 'x y'");
    xy.push_back(float(x));
    xy.push_back(float(y));
  }
  if (expect > 0 && xy.size() != size_t(2 * expect))
    throw InputError("'" + path + "' has " + std::to_string(xy.size() / 2) + " landmarks; expected " +
                     std::to_string(expect) + " (iBUG 68-point order)");
  return xy;
}

void write_pts(const std::string& path, const std::vector<float>& xy) {
  write_atomically(path, [&](std::ostream& out) {
    out << "version: 1\nn_points: " << xy.size() / 2 << "\n{\n";
    for (size_t i = 0; i + 1 < xy.size(); i += 2) {
      if (!std::isfinite(xy[i]) || !std::isfinite(xy[i + 1]))
        throw Error("landmark " + std::to_string(i / 2) + " to write to '" + path + "' is not finite");
      char buf[128];  // "%.4f" of any finite float fits: at most 39 digits + ".dddd" + sign
      std::snprintf(buf, sizeof buf, "%.4f %.4f\n", double(xy[i]), double(xy[i + 1]));
      out << buf;
    }
    out << "}\n";
  });
}

}  // namespace auface::io
