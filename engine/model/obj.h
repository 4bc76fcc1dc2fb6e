#pragma once
// A Wavefront OBJ reader for what face models store: vertex positions ("v x y z") and
// polygon faces ("f a/b/c ..."), 0-based on return. Texture coordinates and normals are
// skipped. Errors name the file and the line.
#include <cstdint>
#include <string>
#include <vector>

namespace auface::model {

struct ObjMesh {
  std::vector<float> positions;        // [V, 3]
  std::vector<uint32_t> face_offsets;  // face f has indices [face_offsets[f], face_offsets[f + 1])
  std::vector<uint32_t> face_indices;
  int64_t vertex_count() const { return static_cast<int64_t>(positions.size() / 3); }
  int64_t face_count() const { return face_offsets.empty() ? 0 : static_cast<int64_t>(face_offsets.size() - 1); }
};

ObjMesh read_obj(const std::string& path, bool read_faces);

// Writes positions and triangles as OBJ (temporary file, then rename).
void write_obj(const std::string& path, const std::vector<float>& positions, const std::vector<uint32_t>& triangles);

}  // namespace auface::model
