#pragma once
// Rasterisation with visibility separated from attributes (nvdiffrast's structure):
//   rasterize():   X f32[B,V,3] (pixels + depth, from project) and triangles u32[T,3]
//                  -> rast f32[B,H,W,4] = (b0, b1, depth, triangle id + 1; 0 = background)
//   interpolate(): attr f32[B,V,C] -> image f32[B,H,W,C]
// Deterministic: the nearest surface wins by a 64-bit atomic minimum of (depth, id), with
// ties broken by the lower triangle id. Conventions in shaders/raster.glsl.
#include <vector>

#include "tensor.h"
#include "vk/recorder.h"

namespace auface::ops {

struct RasterOptions {
  int64_t width = 224, height = 224;
  bool cull_back_faces = true;
};

// zbuf u64[B,H,W] is scratch (filled here).
void rasterize(vk::Recorder& rec, const Tensor& X, const Tensor& triangles, const RasterOptions& o, const Tensor& zbuf,
               const Tensor& rast);
void interpolate(vk::Recorder& rec, const Tensor& attr, const Tensor& rast, const Tensor& triangles, const Tensor& out);

// Backward of interpolate (shaders/raster_interpolate_bwd.comp): g_out f32[B,H,W,C] ->
// g_attr f32[B,V,C] (overwritten) and, through the barycentrics, gX f32[B,V,3] (u, v ADDED;
// depth untouched). Interior gradients only (no silhouette term). Deterministic: fixed-point
// 64-bit integer sums (scale 2^32) in the scratch tensors i64[B,V,C] and i64[B,V,2].
struct InterpolateScratch {
  Tensor attr_fx, x_fx;
};
InterpolateScratch make_interpolate_scratch(vk::Context& ctx, int64_t B, int64_t V, int64_t C);
// What the forward read: attr f32[B,V,C], X f32[B,V,3], rast f32[B,H,W,4], triangles u32[T,3].
struct InterpolateInputs {
  const Tensor& attr;
  const Tensor& X;
  const Tensor& rast;
  const Tensor& triangles;
};
void interpolate_backward(vk::Recorder& rec, const InterpolateInputs& in, const Tensor& g_out, const Tensor& g_attr,
                          const Tensor& gX, const InterpolateScratch& scratch);

namespace ref {
// Per pixel: the covering triangle with the largest depth (ties: lower id); rast as above.
std::vector<double> rasterize(int64_t B, int64_t V, const std::vector<double>& X, const std::vector<uint32_t>& tris,
                              const RasterOptions& o);
std::vector<double> interpolate(int64_t B, int64_t V, int64_t C, const std::vector<double>& attr,
                                const std::vector<double>& rast, const std::vector<uint32_t>& tris,
                                const RasterOptions& o);
// Interpolation with the triangle ids of `rast` held fixed and barycentrics recomputed from X
// (what the backward differentiates), and its backward.
std::vector<double> interpolate_at(int64_t B, int64_t V, int64_t C, const std::vector<double>& attr,
                                   const std::vector<double>& X, const std::vector<double>& rast,
                                   const std::vector<uint32_t>& tris, const RasterOptions& o);
void interpolate_backward(int64_t B, int64_t V, int64_t C, const std::vector<double>& attr,
                          const std::vector<double>& X, const std::vector<double>& rast,
                          const std::vector<uint32_t>& tris, const RasterOptions& o, const std::vector<double>& g_out,
                          std::vector<double>& g_attr, std::vector<double>& gX);
}  // namespace ref

}  // namespace auface::ops
