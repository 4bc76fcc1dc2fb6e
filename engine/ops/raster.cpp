#include "ops/raster.h"

#include <cmath>

#include "vk/context.h"
#include "vk/kernel.h"

namespace auface::ops {

namespace {
struct RasterPush {  // shaders/raster.glsl
  uint32_t B, V, T, W, H, cull, C;
};
static_assert(sizeof(RasterPush) == 28);
}  // namespace

void rasterize(vk::Recorder& rec, const Tensor& X, const Tensor& triangles, const RasterOptions& o, const Tensor& zbuf,
               const Tensor& rast) {
  if (X.rank() != 3) throw InputError("rasterize: " + X.describe() + " must be [B, V, 3]");
  const int64_t B = X.dim(0), V = X.dim(1), T = triangles.numel() / 3;
  if (o.width < 1 || o.height < 1 || o.width > 16384 || o.height > 16384)
    throw InputError("rasterize: image size " + std::to_string(o.width) + "x" + std::to_string(o.height) +
                     " must be 1..16384 on each side");
  X.expect({B, V, 3}, DType::f32);
  triangles.expect({T, 3}, DType::u32);
  zbuf.expect({B, o.height, o.width}, DType::u64);
  rast.expect({B, o.height, o.width, 4}, DType::f32);
  const RasterPush p{
      uint32_t(B), uint32_t(V), uint32_t(T), uint32_t(o.width), uint32_t(o.height), o.cull_back_faces ? 1u : 0u, 0};
  vk::Context& ctx = rec.context();
  if (!ctx.caps().buffer_int64_atomics)
    throw Error("rasterize needs 64-bit buffer atomics (shaderBufferInt64Atomics), which device '" + ctx.caps().name +
                "' lacks");
  // The per-pixel kernels run 256 pixels per workgroup along x (the batch along y).
  const uint64_t max_pixels = uint64_t(ctx.caps().max_workgroup_count[0]) * 256;
  if (uint64_t(o.width) * uint64_t(o.height) > max_pixels)
    throw InputError("image size " + std::to_string(o.width) + "x" + std::to_string(o.height) +
                     " is more than device '" + ctx.caps().name + "' renders in one pass (" +
                     std::to_string(max_pixels) + " pixels, e.g. " +
                     std::to_string(int64_t(std::sqrt(double(max_pixels)))) + " x " +
                     std::to_string(int64_t(std::sqrt(double(max_pixels)))) + "): choose a smaller --size");
  rec.fill(zbuf, 0xffffffffu, "raster/clear");
  rec.dispatch(ctx.kernel("raster"), {X, triangles, zbuf}, p, vk::Groups{uint32_t(vk::ceil_div(T, 64)), uint32_t(B), 1},
               "raster");
  rec.dispatch(ctx.kernel("raster_resolve"), {X, triangles, zbuf, rast}, p,
               vk::Groups{uint32_t(vk::ceil_div(o.width * o.height, 256)), uint32_t(B), 1}, "raster/resolve");
}

void interpolate(vk::Recorder& rec, const Tensor& attr, const Tensor& rast, const Tensor& triangles,
                 const Tensor& out) {
  if (attr.rank() != 3 || rast.rank() != 4) throw InputError("interpolate: attr [B,V,C] and rast [B,H,W,4] expected");
  const int64_t B = attr.dim(0), V = attr.dim(1), C = attr.dim(2), H = rast.dim(1), W = rast.dim(2);
  const int64_t T = triangles.numel() / 3;
  attr.expect({B, V, C}, DType::f32);
  rast.expect({B, H, W, 4}, DType::f32);
  triangles.expect({T, 3}, DType::u32);
  out.expect({B, H, W, C}, DType::f32);
  const RasterPush p{uint32_t(B), uint32_t(V), uint32_t(T), uint32_t(W), uint32_t(H), 0, uint32_t(C)};
  rec.dispatch(rec.context().kernel("raster_interpolate"), {attr, triangles, rast, out}, p,
               vk::Groups{uint32_t(vk::ceil_div(W * H, 256)), uint32_t(B), 1}, "interpolate");
}

InterpolateScratch make_interpolate_scratch(vk::Context& ctx, int64_t B, int64_t V, int64_t C) {
  return InterpolateScratch{Tensor::empty(ctx, {B, V, C}, DType::i64, "interpolate g_attr (fixed point)"),
                            Tensor::empty(ctx, {B, V, 2}, DType::i64, "interpolate gX (fixed point)")};
}

void interpolate_backward(vk::Recorder& rec, const InterpolateInputs& in, const Tensor& g_out, const Tensor& g_attr,
                          const Tensor& gX, const InterpolateScratch& s) {
  const Tensor &attr = in.attr, &X = in.X, &rast = in.rast, &triangles = in.triangles;
  if (attr.rank() != 3 || rast.rank() != 4) throw InputError("interpolate_backward: attr [B,V,C] and rast [B,H,W,4]");
  const int64_t B = attr.dim(0), V = attr.dim(1), C = attr.dim(2), H = rast.dim(1), W = rast.dim(2);
  const int64_t T = triangles.numel() / 3;
  attr.expect({B, V, C}, DType::f32);
  X.expect({B, V, 3}, DType::f32);
  rast.expect({B, H, W, 4}, DType::f32);
  triangles.expect({T, 3}, DType::u32);
  g_out.expect({B, H, W, C}, DType::f32);
  g_attr.expect({B, V, C}, DType::f32);
  gX.expect({B, V, 3}, DType::f32);
  s.attr_fx.expect({B, V, C}, DType::i64);
  s.x_fx.expect({B, V, 2}, DType::i64);
  const RasterPush p{uint32_t(B), uint32_t(V), uint32_t(T), uint32_t(W), uint32_t(H), 0, uint32_t(C)};
  vk::Context& ctx = rec.context();
  rec.fill(s.attr_fx, 0, "interpolate_bwd/clear");
  rec.fill(s.x_fx, 0, "interpolate_bwd/clear");
  rec.dispatch(ctx.kernel("raster_interpolate_bwd"), {attr, X, triangles, rast, g_out, s.attr_fx, s.x_fx}, p,
               vk::Groups{uint32_t(vk::ceil_div(W * H, 256)), uint32_t(B), 1}, "interpolate_bwd/scatter");
  rec.dispatch(ctx.kernel("raster_interpolate_bwd_resolve"), {s.attr_fx, s.x_fx, g_attr, gX}, p,
               vk::groups_1d(ctx, vk::ceil_div(B * V, 256)), "interpolate_bwd/resolve");
}

namespace ref {

std::vector<double> rasterize(int64_t B, int64_t V, const std::vector<double>& X, const std::vector<uint32_t>& tris,
                              const RasterOptions& o) {
  const int64_t W = o.width, H = o.height, T = static_cast<int64_t>(tris.size() / 3);
  std::vector<double> rast(static_cast<size_t>(B * H * W * 4), 0.0), best(static_cast<size_t>(B * H * W), -INFINITY);
  for (int64_t b = 0; b < B; ++b)
    for (int64_t t = 0; t < T; ++t) {
      double q[3][2], z[3];
      for (int k = 0; k < 3; ++k) {
        const double* x = &X[(b * V + tris[3 * t + k]) * 3];
        q[k][0] = x[0];
        q[k][1] = x[1];
        z[k] = x[2];
      }
      auto cr = [](double ax, double ay, double bx, double by) { return ax * by - ay * bx; };
      const double D = cr(q[1][0] - q[0][0], q[1][1] - q[0][1], q[2][0] - q[0][0], q[2][1] - q[0][1]);
      if (std::abs(D) < 1e-8 || (o.cull_back_faces && D > 0)) continue;
      for (int64_t y = 0; y < H; ++y)
        for (int64_t x = 0; x < W; ++x) {
          const double cx = x + 0.5, cy = y + 0.5;
          const double b0 = cr(q[1][0] - cx, q[1][1] - cy, q[2][0] - cx, q[2][1] - cy) / D;
          const double b1 = cr(q[2][0] - cx, q[2][1] - cy, q[0][0] - cx, q[0][1] - cy) / D;
          const double b2 = 1 - b0 - b1;
          if (b0 < 0 || b1 < 0 || b2 < 0) continue;
          const double depth = b0 * z[0] + b1 * z[1] + b2 * z[2];
          const size_t pix = static_cast<size_t>((b * H + y) * W + x);
          if (depth > best[pix]) {  // strict: the first (lowest id) wins ties
            best[pix] = depth;
            rast[4 * pix] = b0;
            rast[4 * pix + 1] = b1;
            rast[4 * pix + 2] = depth;
            rast[4 * pix + 3] = double(t + 1);
          }
        }
    }
  return rast;
}

std::vector<double> interpolate(int64_t B, int64_t V, int64_t C, const std::vector<double>& attr,
                                const std::vector<double>& rast, const std::vector<uint32_t>& tris,
                                const RasterOptions& o) {
  const int64_t P = o.width * o.height;
  std::vector<double> out(static_cast<size_t>(B * P * C), 0.0);
  for (int64_t b = 0; b < B; ++b)
    for (int64_t i = 0; i < P; ++i) {
      const double* r = &rast[4 * (b * P + i)];
      if (r[3] == 0) continue;
      const int64_t t = static_cast<int64_t>(r[3]) - 1;
      const double w[3] = {r[0], r[1], 1 - r[0] - r[1]};
      for (int64_t c = 0; c < C; ++c)
        for (int k = 0; k < 3; ++k) out[(b * P + i) * C + c] += w[k] * attr[(b * V + tris[3 * t + k]) * C + c];
    }
  return out;
}

namespace {
double cr(const double a[2], const double b[2]) { return a[0] * b[1] - a[1] * b[0]; }
}  // namespace

std::vector<double> interpolate_at(int64_t B, int64_t V, int64_t C, const std::vector<double>& attr,
                                   const std::vector<double>& X, const std::vector<double>& rast,
                                   const std::vector<uint32_t>& tris, const RasterOptions& o) {
  const int64_t P = o.width * o.height;
  std::vector<double> out(static_cast<size_t>(B * P * C), 0.0);
  for (int64_t b = 0; b < B; ++b)
    for (int64_t i = 0; i < P; ++i) {
      const double id = rast[4 * (b * P + i) + 3];
      if (id == 0) continue;
      const int64_t t = static_cast<int64_t>(id) - 1;
      double q[3][2];
      for (int k = 0; k < 3; ++k)
        for (int d = 0; d < 2; ++d) q[k][d] = X[(b * V + tris[3 * t + k]) * 3 + d];
      const double c[2] = {i % o.width + 0.5, double(i / o.width) + 0.5};
      double E[3];
      for (int k = 0; k < 3; ++k) {
        const double a[2] = {q[(k + 1) % 3][0] - c[0], q[(k + 1) % 3][1] - c[1]};
        const double bb[2] = {q[(k + 2) % 3][0] - c[0], q[(k + 2) % 3][1] - c[1]};
        E[k] = cr(a, bb);
      }
      const double D = E[0] + E[1] + E[2];
      for (int64_t ch = 0; ch < C; ++ch)
        for (int k = 0; k < 3; ++k) out[(b * P + i) * C + ch] += E[k] / D * attr[(b * V + tris[3 * t + k]) * C + ch];
    }
  return out;
}

void interpolate_backward(int64_t B, int64_t V, int64_t C, const std::vector<double>& attr,
                          const std::vector<double>& X, const std::vector<double>& rast,
                          const std::vector<uint32_t>& tris, const RasterOptions& o, const std::vector<double>& g_out,
                          std::vector<double>& g_attr, std::vector<double>& gX) {
  const int64_t P = o.width * o.height;
  g_attr.assign(static_cast<size_t>(B * V * C), 0.0);
  gX.assign(static_cast<size_t>(B * V * 3), 0.0);
  for (int64_t b = 0; b < B; ++b)
    for (int64_t i = 0; i < P; ++i) {
      const double id = rast[4 * (b * P + i) + 3];
      if (id == 0) continue;
      const int64_t t = static_cast<int64_t>(id) - 1;
      int64_t v[3];
      double q[3][2];
      for (int k = 0; k < 3; ++k) {
        v[k] = tris[3 * t + k];
        for (int d = 0; d < 2; ++d) q[k][d] = X[(b * V + v[k]) * 3 + d];
      }
      const double c[2] = {i % o.width + 0.5, double(i / o.width) + 0.5};
      double E[3], dE[3][3][2] = {};
      for (int k = 0; k < 3; ++k) {
        const int k1 = (k + 1) % 3, k2 = (k + 2) % 3;
        const double w1[2] = {q[k1][0] - c[0], q[k1][1] - c[1]}, w2[2] = {q[k2][0] - c[0], q[k2][1] - c[1]};
        E[k] = cr(w1, w2);
        dE[k][k1][0] = w2[1];
        dE[k][k1][1] = -w2[0];
        dE[k][k2][0] = -w1[1];
        dE[k][k2][1] = w1[0];
      }
      const double D = E[0] + E[1] + E[2];
      double gb[3] = {0, 0, 0};
      for (int64_t ch = 0; ch < C; ++ch) {
        const double g = g_out[(b * P + i) * C + ch];
        for (int k = 0; k < 3; ++k) {
          gb[k] += g * attr[(b * V + v[k]) * C + ch];
          g_attr[(b * V + v[k]) * C + ch] += E[k] / D * g;
        }
      }
      const double gbb = (gb[0] * E[0] + gb[1] * E[1] + gb[2] * E[2]) / D;
      for (int k = 0; k < 3; ++k)
        for (int d = 0; d < 2; ++d) {
          const double dD = dE[0][k][d] + dE[1][k][d] + dE[2][k][d];
          gX[(b * V + v[k]) * 3 + d] +=
              (gb[0] * dE[0][k][d] + gb[1] * dE[1][k][d] + gb[2] * dE[2][k][d] - gbb * dD) / D;
        }
    }
}

}  // namespace ref

}  // namespace auface::ops
