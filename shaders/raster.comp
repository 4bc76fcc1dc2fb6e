#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_shader_atomic_int64 : require
// Visibility pass (nvdiffrast's split: visibility first, attributes later). One invocation
// per (triangle, image): walks the pixel centres of its screen bounding box, tests them with
// the edge functions (inclusive, so shared edges are covered by both neighbours and the
// depth test decides) and keeps the nearest with a 64-bit atomic minimum of
// (depth, triangle id) (raster.glsl). Degenerate (|D| < 1e-8 pixel^2), off-screen and, with
// cull = 1, back-facing triangles are skipped. No fixed-capacity buffer: nothing can
// overflow. zbuf must start at all ones (background).
#include "raster.glsl"
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Xb { float X[]; };      // [B,V,3]
layout(std430, binding = 1) readonly buffer Tri { uint tri[]; };    // [T,3]
layout(std430, binding = 2) buffer Z { uint64_t zbuf[]; };          // [B,H,W]
void main() {
  const uint t = gl_GlobalInvocationID.x, b = gl_WorkGroupID.y;
  if (t >= p.T) return;
  vec2 q[3];
  float z[3];
  for (uint k = 0u; k < 3u; ++k) {
    const uint o = (b * p.V + tri[3u * t + k]) * 3u;
    q[k] = vec2(X[o], X[o + 1u]);
    z[k] = X[o + 2u];
  }
  const float D = cross2(q[1] - q[0], q[2] - q[0]);
  if (abs(D) < 1e-8 || isnan(D)) return;
  // Model triangles are counter-clockwise seen from outside; image y points down, so a
  // front face has D < 0 on screen.
  if (p.cull != 0u && D > 0.0) return;
  const vec2 lo = min(q[0], min(q[1], q[2])), hi = max(q[0], max(q[1], q[2]));
  const int x0 = max(0, int(ceil(lo.x - 0.5))), x1 = min(int(p.W) - 1, int(floor(hi.x - 0.5)));
  const int y0 = max(0, int(ceil(lo.y - 0.5))), y1 = min(int(p.H) - 1, int(floor(hi.y - 0.5)));
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x) {
      const vec2 c = vec2(x, y) + 0.5;
      const float e0 = cross2(q[1] - c, q[2] - c) / D, e1 = cross2(q[2] - c, q[0] - c) / D;
      const float e2 = 1.0 - e0 - e1;
      if (e0 < 0.0 || e1 < 0.0 || e2 < 0.0) continue;
      const float depth = e0 * z[0] + e1 * z[1] + e2 * z[2];
      atomicMin(zbuf[(b * p.H + uint(y)) * p.W + uint(x)], pack_depth(depth, t));
    }
}
