#pragma once
// Mesh helpers on the CPU (double precision where it matters): edges, surface distances,
// area-weighted normals, the cotangent Laplacian's low-frequency eigenbasis.
#include <cstdint>
#include <vector>

namespace auface::model {

// For each vertex, its neighbours and the Euclidean edge lengths (positions [V, 3]).
struct Adjacency {
  std::vector<std::vector<std::pair<uint32_t, float>>> nbr;
};
Adjacency edge_adjacency(const std::vector<uint32_t>& triangles, const std::vector<float>& positions, int64_t V);

// Shortest distance along mesh edges from every vertex to the nearest source vertex
// (multi-source Dijkstra); +inf where unreachable.
std::vector<float> surface_distance(const Adjacency& adj, const std::vector<uint32_t>& sources);

// Area-weighted vertex normals (unit length; zero for isolated vertices), double precision.
std::vector<double> vertex_normals(const std::vector<uint32_t>& triangles, const std::vector<float>& positions,
                                   int64_t V);

// The `count` smallest eigenpairs of the cotangent Laplacian L phi = lambda M phi (M: lumped
// vertex areas), phi M-orthonormal, ascending lambda; deterministic (fixed seed).
struct Eigenbasis {
  std::vector<double> values;   // [count]
  std::vector<double> vectors;  // [count, V]
};
Eigenbasis laplacian_eigenbasis(const std::vector<uint32_t>& triangles, const std::vector<float>& positions, int64_t V,
                                int count);

}  // namespace auface::model
