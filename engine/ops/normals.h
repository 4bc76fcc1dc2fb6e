#pragma once
// Area-weighted vertex normals with backward (shaders/normals*.comp; derivation in
// normals_bwd.comp). Each vertex gathers its triangles through a CSR list in a fixed order,
// so forward and backward are deterministic without atomics.
#include <vector>

#include "tensor.h"
#include "vk/recorder.h"

namespace auface::ops {

// Vertex -> (3 t + corner) lists of a triangle mesh, CSR: offsets u32[V+1], entries u32[3T].
struct VertexTriangles {
  Tensor triangles, offsets, entries;
  int64_t V = 0, T = 0;
};
VertexTriangles make_vertex_triangles(vk::Context& ctx, const std::vector<uint32_t>& triangles, int64_t V);

// Which frame the positions are in. Image: X from project (u right, v down, depth); the
// normals are then returned in the camera frame (x right, y up, z toward the camera).
enum class NormalFrame { Same, CameraFromImage };

// P f32[B,V,3] -> N f32[B,V,3] (unit; 0 at isolated vertices) and the face normals
// face f32[B,T,3] (from make_face_normals; written: the backward reads them).
Tensor make_face_normals(vk::Context& ctx, int64_t B, const VertexTriangles& topo);
void normals_forward(vk::Recorder& rec, const VertexTriangles& topo, const Tensor& P, const Tensor& face,
                     const Tensor& N, NormalFrame frame = NormalFrame::Same);
// Scratch of the backward: gm f32[B,V,3], corner terms f32[B,T,9].
struct NormalsScratch {
  Tensor gm, corner;
};
NormalsScratch make_normals_scratch(vk::Context& ctx, int64_t B, const VertexTriangles& topo);
// gN f32[B,V,3] -> gP f32[B,V,3] (overwritten); face: the forward's face normals of P.
void normals_backward(vk::Recorder& rec, const VertexTriangles& topo, const Tensor& P, const Tensor& face,
                      const Tensor& gN, const Tensor& gP, const NormalsScratch& scratch,
                      NormalFrame frame = NormalFrame::Same);

namespace ref {
std::vector<double> normals_forward(const std::vector<uint32_t>& tris, int64_t B, int64_t V,
                                    const std::vector<double>& P);
std::vector<double> normals_backward(const std::vector<uint32_t>& tris, int64_t B, int64_t V,
                                     const std::vector<double>& P, const std::vector<double>& gN);
}  // namespace ref

}  // namespace auface::ops
