#version 450
#extension GL_GOOGLE_include_directive : require
// Barycentric interpolation of per-vertex attributes: out[b,y,x,c] = sum_i b_i attr[b, v_i, c]
// over the pixel's triangle (rast from raster_resolve.comp); 0 on the background.
// One invocation per (pixel, image). The backward (to attributes and to screen positions
// through the barycentrics' derivatives) is raster_interpolate_bwd.comp.
#include "raster.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer At { float attr[]; };   // [B,V,C]
layout(std430, binding = 1) readonly buffer Tri { uint tri[]; };    // [T,3]
layout(std430, binding = 2) readonly buffer R { vec4 rast[]; };     // [B,H,W,4]
layout(std430, binding = 3) writeonly buffer O { float out_[]; };   // [B,H,W,C]
void main() {
  const uint b = gl_WorkGroupID.y, i = gl_WorkGroupID.x * 256u + gl_LocalInvocationID.x;
  if (i >= p.W * p.H) return;
  const uint pix = b * p.W * p.H + i;
  const vec4 r = rast[pix];
  const uint id = uint(r.w);
  if (id == 0u) {
    for (uint c = 0u; c < p.C; ++c) out_[pix * p.C + c] = 0.0;
    return;
  }
  const uint t = id - 1u;
  const float w[3] = float[3](r.x, r.y, 1.0 - r.x - r.y);
  for (uint c = 0u; c < p.C; ++c) {
    float s = 0.0;
    for (uint k = 0u; k < 3u; ++k) s += w[k] * attr[(b * p.V + tri[3u * t + k]) * p.C + c];
    out_[pix * p.C + c] = s;
  }
}
