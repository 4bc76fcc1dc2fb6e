#include "model/obj.h"

#include <charconv>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "error.h"
#include "io/atomic_file.h"

namespace auface::model {

namespace {

std::string slurp(const std::string& path) { return io::read_text_file(path, io::kMaxLargeText, "OBJ mesh"); }

}  // namespace

ObjMesh read_obj(const std::string& path, bool read_faces) {
  const std::string text = slurp(path);
  ObjMesh m;
  if (read_faces) m.face_offsets.push_back(0);
  const char* p = text.data();
  const char* end = p + text.size();
  int64_t line = 0;
  auto fail = [&](const std::string& why) -> InputError {
    return InputError("'" + path + "' line " + std::to_string(line) + ": " + why);
  };
  while (p < end) {
    ++line;
    const char* eol = static_cast<const char*>(memchr(p, '\n', static_cast<size_t>(end - p)));
    if (!eol) eol = end;
    if (eol - p > 2 && p[0] == 'v' && (p[1] == ' ' || p[1] == '\t')) {
      const char* q = p + 2;
      for (int k = 0; k < 3; ++k) {
        while (q < eol && (*q == ' ' || *q == '\t')) ++q;
        float v = 0;
        auto [next, ec] = std::from_chars(q, eol, v);
        if (ec != std::errc()) throw fail("a vertex needs three numbers");
        m.positions.push_back(v);
        q = next;
      }
    } else if (read_faces && eol - p > 2 && p[0] == 'f' && (p[1] == ' ' || p[1] == '\t')) {
      const char* q = p + 2;
      int corners = 0;
      while (true) {
        while (q < eol && (*q == ' ' || *q == '\t' || *q == '\r')) ++q;
        if (q >= eol) break;
        long idx = 0;
        auto [next, ec] = std::from_chars(q, eol, idx);
        if (ec != std::errc() || idx == 0) throw fail("bad face index");
        const long nv = static_cast<long>(m.positions.size() / 3);
        const long zero_based = idx > 0 ? idx - 1 : nv + idx;  // negative: relative to the last vertex
        if (zero_based < 0) throw fail("face index " + std::to_string(idx) + " refers to no vertex");
        m.face_indices.push_back(static_cast<uint32_t>(zero_based));
        ++corners;
        q = next;
        while (q < eol && *q != ' ' && *q != '\t' && *q != '\r') ++q;  // skip /vt/vn
      }
      if (corners < 3) throw fail("a face needs at least three corners");
      m.face_offsets.push_back(static_cast<uint32_t>(m.face_indices.size()));
    }
    p = eol + 1;
  }
  if (m.positions.empty()) throw InputError("'" + path + "' has no vertices: not an OBJ mesh, or truncated");
  for (uint32_t i : m.face_indices)
    if (i >= m.positions.size() / 3)
      throw InputError("'" + path + "': a face refers to vertex " + std::to_string(i + 1) + " of " +
                       std::to_string(m.positions.size() / 3));
  return m;
}

void write_obj(const std::string& path, const std::vector<float>& pos, const std::vector<uint32_t>& tris) {
  io::write_atomically(path, [&](std::ostream& out) {
    char buf[96];
    out << "# written by auface\n";
    for (size_t i = 0; i + 2 < pos.size(); i += 3) {
      std::snprintf(buf, sizeof buf, "v %.6f %.6f %.6f\n", pos[i], pos[i + 1], pos[i + 2]);
      out << buf;
    }
    for (size_t t = 0; t + 2 < tris.size(); t += 3) {
      std::snprintf(buf, sizeof buf, "f %u %u %u\n", tris[t] + 1, tris[t + 1] + 1, tris[t + 2] + 1);
      out << buf;
    }
  });
}

}  // namespace auface::model
