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
  const RasterPush p{uint32_t(B), uint32_t(V), uint32_t(T), uint32_t(o.width), uint32_t(o.height),
                     o.cull_back_faces ? 1u : 0u, 0};
  vk::Context& ctx = rec.context();
  if (!ctx.caps().buffer_int64_atomics)
    throw Error("rasterize needs 64-bit buffer atomics (shaderBufferInt64Atomics), which device '" + ctx.caps().name +
                "' lacks");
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
  rec.dispatch(rec.context().kernel("interpolate"), {attr, triangles, rast, out}, p,
               vk::Groups{uint32_t(vk::ceil_div(W * H, 256)), uint32_t(B), 1}, "interpolate");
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

}  // namespace ref

}  // namespace auface::ops
