#pragma once
// Small-vector math for the CPU references (namespace ref of each op) with GLM's double types,
// so a reference reads line by line like its shader (vec3 / mat3 there, dvec3 / dmat3 here).
// GLM matrices are column-major as in GLSL: m[c][r] is row r of column c.
#include <glm/glm.hpp>
#include <vector>

namespace auface::ops::ref {

using glm::dmat3;
using glm::dvec3;

// Element i of an [.., 3] array (x, y, z consecutive).
inline dvec3 load3(const std::vector<double>& a, size_t i) { return dvec3(a[3 * i], a[3 * i + 1], a[3 * i + 2]); }
inline void add3(std::vector<double>& a, size_t i, const dvec3& v) {
  a[3 * i] += v.x;
  a[3 * i + 1] += v.y;
  a[3 * i + 2] += v.z;
}

// A matrix written row by row, as it is printed (GLM's constructor takes columns).
inline dmat3 from_rows(double a, double b, double c, double d, double e, double f, double g, double h, double i) {
  return glm::transpose(dmat3(a, b, c, d, e, f, g, h, i));
}

// sum_ij A_ij B_ij
inline double frobenius(const dmat3& A, const dmat3& B) {
  return glm::dot(A[0], B[0]) + glm::dot(A[1], B[1]) + glm::dot(A[2], B[2]);
}

}  // namespace auface::ops::ref
