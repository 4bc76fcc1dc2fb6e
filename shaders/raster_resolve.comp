#version 450
#extension GL_GOOGLE_include_directive : require
// Resolves the visibility buffer to rast[b,y,x] = (b0, b1, depth, tri + 1) with
// barycentrics recomputed at the pixel centre from the winning triangle (b2 = 1 - b0 - b1);
// background pixels get (0, 0, 0, 0). One invocation per (pixel, image).
#include "raster.glsl"
#include "common.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Xb { float X[]; };      // [B,V,3]
layout(std430, binding = 1) readonly buffer Tri { uint tri[]; };    // [T,3]
layout(std430, binding = 2) readonly buffer Z { uint64_t zbuf[]; }; // [B,H,W]
layout(std430, binding = 3) writeonly buffer R { vec4 rast[]; };    // [B,H,W,4]
void main() {
  const uint b = gl_WorkGroupID.y, i = gl_WorkGroupID.x * 256u + gl_LocalInvocationID.x;
  if (i >= p.W * p.H) return;
  const uint pix = b * p.W * p.H + i;
  const uint64_t key = zbuf[pix];
  const uint id = uint(key & 0xffffffffUL);
  if (key == ~0UL || id == 0u) {
    rast[pix] = vec4(0.0);
    return;
  }
  const uint t = id - 1u;
  vec2 q[3];
  float z[3];
  for (uint k = 0u; k < 3u; ++k) {
    const uint o = (b * p.V + tri[3u * t + k]) * 3u;
    q[k] = vec2(X[o], X[o + 1u]);
    z[k] = X[o + 2u];
  }
  const vec2 c = vec2(float(i % p.W), float(i / p.W)) + 0.5;
  const float D = cross2(q[1] - q[0], q[2] - q[0]);
  const float b0 = cross2(q[1] - c, q[2] - c) / D, b1 = cross2(q[2] - c, q[0] - c) / D;
  const float b2 = 1.0 - b0 - b1;
  rast[pix] = vec4(b0, b1, b0 * z[0] + b1 * z[1] + b2 * z[2], float(id));
}
