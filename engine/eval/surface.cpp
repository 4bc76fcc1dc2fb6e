#include "eval/surface.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "error.h"

namespace auface::eval {

namespace {

using V3 = std::array<double, 3>;
V3 sub(const double* a, const double* b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
double dot(const V3& a, const V3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
V3 along(const double* a, const V3& d, double t) { return {a[0] + t * d[0], a[1] + t * d[1], a[2] + t * d[2]}; }
double dist2(const double* p, const V3& q) {
  const double x = p[0] - q[0], y = p[1] - q[1], z = p[2] - q[2];
  return x * x + y * y + z * z;
}

// Closest point of segment [a, b] to p.
V3 on_segment(const double* p, const double* a, const double* b) {
  const V3 ab = sub(b, a);
  const double l2 = dot(ab, ab);
  if (!(l2 > 0)) return {a[0], a[1], a[2]};
  const double t = std::clamp(dot(sub(p, a), ab) / l2, 0.0, 1.0);
  return along(a, ab, t);
}

}  // namespace

std::array<double, 3> closest_on_triangle(const double* p, const double* a, const double* b, const double* c) {
  // Voronoi regions of the vertices, then of the edges, else the interior (barycentric).
  const V3 ab = sub(b, a), ac = sub(c, a), ap = sub(p, a);
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return {a[0], a[1], a[2]};
  const V3 bp = sub(p, b);
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return {b[0], b[1], b[2]};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return along(a, ab, d1 / (d1 - d3));
  const V3 cp = sub(p, c);
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return {c[0], c[1], c[2]};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return along(a, ac, d2 / (d2 - d6));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return along(b, sub(c, b), (d4 - d3) / ((d4 - d3) + (d5 - d6)));
  const double denom = va + vb + vc;
  if (!(denom > 0)) {  // degenerate (zero-area) triangle: the nearest of its edges
    const V3 e[3] = {on_segment(p, a, b), on_segment(p, b, c), on_segment(p, c, a)};
    int best = 0;
    for (int i = 1; i < 3; ++i)
      if (dist2(p, e[i]) < dist2(p, e[best])) best = i;
    return e[best];
  }
  const double v = vb / denom, w = vc / denom;
  return {a[0] + ab[0] * v + ac[0] * w, a[1] + ab[1] * v + ac[1] * w, a[2] + ab[2] * v + ac[2] * w};
}

SurfaceIndex::SurfaceIndex(const Mesh& m) {
  const int64_t T = m.triangle_count(), V = m.vertex_count();
  if (T == 0) throw InputError("surface index: the mesh has no triangles");
  if (T > std::numeric_limits<int32_t>::max() / 2) throw InputError("surface index: too many triangles");
  corners_.resize(size_t(T) * 9);
  std::vector<double> centroid(size_t(T) * 3, 0.0);
  for (int64_t t = 0; t < T; ++t)
    for (int k = 0; k < 3; ++k) {
      const uint32_t i = m.f[size_t(t * 3 + k)];
      if (int64_t(i) >= V)
        throw InputError("surface index: triangle " + std::to_string(t) + " names vertex " + std::to_string(i) +
                         " of " + std::to_string(V));
      for (int d = 0; d < 3; ++d) {
        corners_[size_t(t * 9 + k * 3 + d)] = m.v[size_t(i) * 3 + size_t(d)];
        centroid[size_t(t * 3 + d)] += m.v[size_t(i) * 3 + size_t(d)] / 3.0;
      }
    }
  order_.resize(size_t(T));
  std::iota(order_.begin(), order_.end(), 0);
  nodes_.reserve(size_t(2 * T));
  build(0, int32_t(T), centroid);
}

int32_t SurfaceIndex::build(int32_t first, int32_t count, std::vector<double>& centroid) {
  const int32_t id = int32_t(nodes_.size());
  nodes_.push_back({});
  Node n;
  for (int d = 0; d < 3; ++d) {
    n.lo[d] = std::numeric_limits<double>::infinity();
    n.hi[d] = -std::numeric_limits<double>::infinity();
  }
  double clo[3], chi[3];
  for (int d = 0; d < 3; ++d) {
    clo[d] = std::numeric_limits<double>::infinity();
    chi[d] = -std::numeric_limits<double>::infinity();
  }
  for (int32_t i = first; i < first + count; ++i) {
    const int32_t t = order_[size_t(i)];
    for (int k = 0; k < 3; ++k)
      for (int d = 0; d < 3; ++d) {
        const double x = corners_[size_t(t) * 9 + size_t(k * 3 + d)];
        n.lo[d] = std::min(n.lo[d], x);
        n.hi[d] = std::max(n.hi[d], x);
      }
    for (int d = 0; d < 3; ++d) {
      clo[d] = std::min(clo[d], centroid[size_t(t) * 3 + size_t(d)]);
      chi[d] = std::max(chi[d], centroid[size_t(t) * 3 + size_t(d)]);
    }
  }
  int axis = 0;
  for (int d = 1; d < 3; ++d)
    if (chi[d] - clo[d] > chi[axis] - clo[axis]) axis = d;
  if (count <= 4 || !(chi[axis] > clo[axis])) {
    n.first = first;
    n.count = count;
    nodes_[size_t(id)] = n;
    return id;
  }
  // Median split by centroid; ties broken by triangle index so the tree is deterministic.
  const int32_t half = count / 2;
  std::nth_element(
      order_.begin() + first, order_.begin() + first + half, order_.begin() + first + count, [&](int32_t a, int32_t b) {
        const double ca = centroid[size_t(a) * 3 + size_t(axis)], cb = centroid[size_t(b) * 3 + size_t(axis)];
        return ca < cb || (ca == cb && a < b);
      });
  n.left = build(first, half, centroid);
  n.right = build(first + half, count - half, centroid);
  nodes_[size_t(id)] = n;
  return id;
}

void SurfaceIndex::visit(const double* p, double* best_d2, Closest* best, int32_t t) const {
  const double* c = &corners_[size_t(t) * 9];
  const V3 q = closest_on_triangle(p, c, c + 3, c + 6);
  const double d2 = dist2(p, q);
  if (d2 < *best_d2 || (d2 == *best_d2 && t < best->triangle)) {
    *best_d2 = d2;
    best->point = q;
    best->triangle = t;
  }
}

Closest SurfaceIndex::closest(const double* p) const {
  auto box_d2 = [&](const Node& n) {
    double s = 0;
    for (int d = 0; d < 3; ++d) {
      const double e = p[d] < n.lo[d] ? n.lo[d] - p[d] : (p[d] > n.hi[d] ? p[d] - n.hi[d] : 0.0);
      s += e * e;
    }
    return s;
  };
  Closest best;
  double best_d2 = std::numeric_limits<double>::infinity();
  int32_t stack[128];
  int sp = 0;
  stack[sp++] = 0;
  while (sp > 0) {
    const Node& n = nodes_[size_t(stack[--sp])];
    if (box_d2(n) > best_d2) continue;
    if (n.left < 0) {
      for (int32_t i = n.first; i < n.first + n.count; ++i) visit(p, &best_d2, &best, order_[size_t(i)]);
      continue;
    }
    const double dl = box_d2(nodes_[size_t(n.left)]), dr = box_d2(nodes_[size_t(n.right)]);
    // Push the farther child first so the nearer one is searched first.
    if (dl <= dr) {
      stack[sp++] = n.right;
      stack[sp++] = n.left;
    } else {
      stack[sp++] = n.left;
      stack[sp++] = n.right;
    }
  }
  best.distance = std::sqrt(best_d2);
  return best;
}

Closest SurfaceIndex::brute_force(const double* p) const {
  Closest best;
  double best_d2 = std::numeric_limits<double>::infinity();
  for (int32_t t = 0; t < int32_t(triangles()); ++t) visit(p, &best_d2, &best, t);
  best.distance = std::sqrt(best_d2);
  return best;
}

std::array<double, 3> SurfaceIndex::normal(int64_t triangle) const {
  const double* c = &corners_[size_t(triangle) * 9];
  const V3 u = sub(c + 3, c), w = sub(c + 6, c);
  V3 n = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
  const double l = std::sqrt(dot(n, n));
  if (!(l > 0)) return {0, 0, 0};
  return {n[0] / l, n[1] / l, n[2] / l};
}

}  // namespace auface::eval
