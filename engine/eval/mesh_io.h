#pragma once
// Meshes and 3D landmarks as evaluation reads them: predictions and ground-truth scans in
// any topology, frame and unit. Formats: Wavefront .obj (auface's reader), .ply (Open3D),
// VRML97 .wrl / .vrml (BU-3DFE's scans; Coin3D, with every Transform applied). Polygons are
// split into triangle fans. Errors name the file and the fix.
#include <cstdint>
#include <string>
#include <vector>

namespace auface::eval {

struct Mesh {
  std::vector<double> v;    // [V, 3]
  std::vector<uint32_t> f;  // [T, 3]
  int64_t vertex_count() const { return int64_t(v.size() / 3); }
  int64_t triangle_count() const { return int64_t(f.size() / 3); }
};

Mesh read_mesh(const std::string& path);

// A 3D landmark file: MeshLab's picked points (.pp, NoW's scan landmarks: the <point x= y= z=>
// elements in file order) or text (.txt / .csv: one "x y z" per line, spaces or commas).
// Exactly `count` finite points.
std::vector<double> read_landmarks_3d(const std::string& path, int count);

// The landmarks a mesh's own vertices give (e.g. the model's /landmarks/now7).
std::vector<double> vertex_landmarks(const Mesh& m, const std::vector<uint32_t>& vertices, const std::string& what);

}  // namespace auface::eval
