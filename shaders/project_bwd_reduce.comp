#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of project.comp, step 2 of 3 (derivation in project_bwd_shape.comp): one
// workgroup per (image b, quantity q), q < 9: M[b][q/3][q%3] = sum_v g'_i (S - c)_j; q = 9:
// sum_v gu; q = 10: sum_v gv. Fixed order: invocation t adds v = t, t+256, ..., then a fixed
// shared-memory tree. Output red[b*11 + q].
#include "kernel_limits.h"
#include "project.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Shape { float S[]; };  // [B,V,3]
layout(std430, binding = 1) readonly buffer GX { float gX[]; };    // [B,V,3]
layout(std430, binding = 2) writeonly buffer Red { float red[]; }; // [B,AUFACE_PROJECT_SCRATCH_PER_IMAGE]
shared float part[256];
void main() {
  const uint b = gl_WorkGroupID.y, q = gl_WorkGroupID.x, t = gl_LocalInvocationID.x;
  float acc = 0.0;
  for (uint v = t; v < p.V; v += 256u) {
    const uint o = (b * p.V + v) * 3u;
    if (q < 9u) {
      const uint i = q / 3u, j = q % 3u;
      const float gi = i == 1u ? -gX[o + 1u] : gX[o + i];
      const float c = j == 0u ? p.cx : (j == 1u ? p.cy : p.cz);
      acc += gi * (S[o + j] - c);
    } else {
      acc += gX[o + (q - 9u)];
    }
  }
  part[t] = acc;
  barrier();
  for (uint w = 128u; w > 0u; w >>= 1u) {
    if (t < w) part[t] += part[t + w];
    barrier();
  }
  if (t == 0u) red[b * AUFACE_PROJECT_SCRATCH_PER_IMAGE + q] = part[0];
}
