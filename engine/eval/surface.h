#pragma once
// Exact closest points on a triangle mesh, in double precision, through a bounding-volume
// hierarchy over its triangles (median split on the longest axis). Queries are exact: the
// same point-triangle distance as a brute-force scan over every triangle, only fewer of them
// evaluated (tests/test_eval.cpp checks equality).
#include <array>
#include <cstdint>
#include <vector>

#include "eval/mesh_io.h"

namespace auface::eval {

struct Closest {
  double distance = 0;            // Euclidean, unsigned
  std::array<double, 3> point{};  // on the surface
  int64_t triangle = -1;
};

// The closest point of triangle (a, b, c) to p (Ericson, Real-Time Collision Detection 5.1.5).
std::array<double, 3> closest_on_triangle(const double* p, const double* a, const double* b, const double* c);

class SurfaceIndex {
 public:
  explicit SurfaceIndex(const Mesh& m);  // keeps a copy of the mesh's triangles' corners
  Closest closest(const double* p) const;
  Closest brute_force(const double* p) const;            // for tests: every triangle
  std::array<double, 3> normal(int64_t triangle) const;  // unit; zero for a degenerate one
  int64_t triangles() const { return int64_t(corners_.size() / 9); }

 private:
  struct Node {
    double lo[3], hi[3];
    int32_t left = -1, right = -1;  // children, or -1 for a leaf
    int32_t first = 0, count = 0;   // leaf: order_[first .. first + count)
  };
  std::vector<double> corners_;  // [T, 3 corners, 3]
  std::vector<int32_t> order_;
  std::vector<Node> nodes_;
  int32_t build(int32_t first, int32_t count, std::vector<double>& centroid);
  void visit(const double* p, double* best_d2, Closest* best, int32_t t) const;
};

}  // namespace auface::eval
