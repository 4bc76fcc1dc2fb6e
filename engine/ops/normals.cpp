#include "ops/normals.h"

#include <cmath>

#include "ops/ref_math.h"
#include "vk/context.h"
#include "vk/kernel.h"

namespace auface::ops {

namespace {
struct NormalsPush {
  uint32_t B, V, T, flip;
};
static_assert(sizeof(NormalsPush) == 16);

NormalsPush check(const VertexTriangles& topo, const Tensor& P, NormalFrame frame, const char* op) {
  if (P.rank() != 3) throw InputError(std::string(op) + ": " + P.describe() + " must be [B, V, 3]");
  P.expect({-1, topo.V, 3}, DType::f32);
  return NormalsPush{uint32_t(P.dim(0)), uint32_t(topo.V), uint32_t(topo.T),
                     frame == NormalFrame::CameraFromImage ? 1u : 0u};
}
}  // namespace

VertexTriangles make_vertex_triangles(vk::Context& ctx, const std::vector<uint32_t>& tris, int64_t V) {
  const int64_t T = static_cast<int64_t>(tris.size() / 3);
  std::vector<uint32_t> offsets(static_cast<size_t>(V + 1), 0), entries(tris.size());
  for (uint32_t v : tris) {
    if (v >= V) throw InputError("triangle vertex " + std::to_string(v) + " is not below " + std::to_string(V));
    ++offsets[v + 1];
  }
  for (int64_t v = 0; v < V; ++v) offsets[v + 1] += offsets[v];
  std::vector<uint32_t> fill(offsets.begin(), offsets.end() - 1);
  for (size_t e = 0; e < tris.size(); ++e)
    entries[fill[tris[e]]++] = static_cast<uint32_t>(e);  // 3 t + corner, ascending
  VertexTriangles topo;
  topo.V = V;
  topo.T = T;
  topo.triangles = Tensor::from<uint32_t>(ctx, tris, {T, 3}, "triangles");
  topo.offsets = Tensor::from<uint32_t>(ctx, offsets, {V + 1}, "vertex-triangle offsets");
  topo.entries = Tensor::from<uint32_t>(ctx, entries, {3 * T}, "vertex-triangle entries");
  return topo;
}

Tensor make_face_normals(vk::Context& ctx, int64_t B, const VertexTriangles& topo) {
  return Tensor::empty(ctx, {B, topo.T, 3}, DType::f32, "face normals");
}

void normals_forward(vk::Recorder& rec, const VertexTriangles& topo, const Tensor& P, const Tensor& face,
                     const Tensor& N, NormalFrame frame) {
  const NormalsPush p = check(topo, P, frame, "normals");
  face.expect({p.B, p.T, 3}, DType::f32);
  N.expect({p.B, p.V, 3}, DType::f32);
  vk::Context& ctx = rec.context();
  rec.dispatch(ctx.kernel("normals_face"), {P, topo.triangles, face}, p,
               vk::Groups{uint32_t(vk::ceil_div(p.T, 256)), p.B, 1}, "normals/face");
  rec.dispatch(ctx.kernel("normals"), {face, topo.offsets, topo.entries, N}, p,
               vk::Groups{uint32_t(vk::ceil_div(p.V, 256)), p.B, 1}, "normals");
}

NormalsScratch make_normals_scratch(vk::Context& ctx, int64_t B, const VertexTriangles& topo) {
  return NormalsScratch{Tensor::empty(ctx, {B, topo.V, 3}, DType::f32, "normals gm"),
                        Tensor::empty(ctx, {B, topo.T, 9}, DType::f32, "normals corner terms")};
}

void normals_backward(vk::Recorder& rec, const VertexTriangles& topo, const Tensor& P, const Tensor& face,
                      const Tensor& gN, const Tensor& gP, const NormalsScratch& s, NormalFrame frame) {
  const NormalsPush p = check(topo, P, frame, "normals_backward");
  face.expect({p.B, p.T, 3}, DType::f32);
  gN.expect({p.B, p.V, 3}, DType::f32);
  gP.expect({p.B, p.V, 3}, DType::f32);
  s.gm.expect({p.B, p.V, 3}, DType::f32);
  s.corner.expect({p.B, p.T, 9}, DType::f32);
  vk::Context& ctx = rec.context();
  const vk::Groups per_vertex{uint32_t(vk::ceil_div(p.V, 256)), p.B, 1},
      per_tri{uint32_t(vk::ceil_div(p.T, 256)), p.B, 1};
  rec.dispatch(ctx.kernel("normals_bwd_m"), {face, topo.offsets, topo.entries, gN, s.gm}, p, per_vertex,
               "normals_bwd/m");
  rec.dispatch(ctx.kernel("normals_bwd_tri"), {P, topo.triangles, s.gm, s.corner}, p, per_tri, "normals_bwd/tri");
  rec.dispatch(ctx.kernel("normals_bwd"), {topo.offsets, topo.entries, s.corner, gP}, p, per_vertex,
               "normals_bwd/gather");
}

namespace ref {

// m_v = sum of the (unnormalised, area-weighted) normals of the triangles around v.
std::vector<double> summed_normals(const std::vector<uint32_t>& tris, int64_t B, int64_t V,
                                   const std::vector<double>& P) {
  std::vector<double> m(static_cast<size_t>(B * V * 3), 0.0);
  for (int64_t b = 0; b < B; ++b)
    for (size_t t = 0; t + 2 < tris.size(); t += 3) {
      const size_t o = static_cast<size_t>(b * V);
      const dvec3 a = load3(P, o + tris[t]), bb = load3(P, o + tris[t + 1]), c = load3(P, o + tris[t + 2]);
      const dvec3 n = glm::cross(bb - a, c - a);
      for (int k = 0; k < 3; ++k) add3(m, o + tris[t + k], n);
    }
  return m;
}

std::vector<double> normals_forward(const std::vector<uint32_t>& tris, int64_t B, int64_t V,
                                    const std::vector<double>& P) {
  std::vector<double> m = summed_normals(tris, B, V, P);
  for (size_t v = 0; v < m.size() / 3; ++v) {
    const double len = glm::length(load3(m, v));
    for (int k = 0; k < 3; ++k) m[3 * v + k] = len > 0 ? m[3 * v + k] / len : 0.0;
  }
  return m;
}

std::vector<double> normals_backward(const std::vector<uint32_t>& tris, int64_t B, int64_t V,
                                     const std::vector<double>& P, const std::vector<double>& gN) {
  const std::vector<double> m = summed_normals(tris, B, V, P);
  std::vector<double> gm(m.size(), 0.0), gP(m.size(), 0.0);
  for (size_t v = 0; v < m.size() / 3; ++v) {
    const double len = glm::length(load3(m, v));
    if (len <= 0) continue;
    const dvec3 n = load3(m, v) / len, g = load3(gN, v);
    add3(gm, v, (g - n * glm::dot(n, g)) / len);
  }
  for (int64_t b = 0; b < B; ++b)
    for (size_t t = 0; t + 2 < tris.size(); t += 3) {
      const size_t o = static_cast<size_t>(b * V);
      const size_t ia = o + tris[t], ib = o + tris[t + 1], ic = o + tris[t + 2];
      const dvec3 a = load3(P, ia), e1 = load3(P, ib) - a, e2 = load3(P, ic) - a;
      const dvec3 gt = load3(gm, ia) + load3(gm, ib) + load3(gm, ic);
      const dvec3 gb = glm::cross(e2, gt), gc = glm::cross(gt, e1);
      add3(gP, ib, gb);
      add3(gP, ic, gc);
      add3(gP, ia, -(gb + gc));
    }
  return gP;
}

}  // namespace ref

}  // namespace auface::ops
