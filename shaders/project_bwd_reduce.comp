#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of project.comp, step 2 of 3 (derivation in project_bwd_shape.comp): one
// workgroup per (image b, quantity q), q < 9: M[b][q/3][q%3] = sum_v g'_i (S - c)_j; q = 9:
// sum_v gu; q = 10: sum_v gv (g taken through the camera's perspective factor first). Fixed order: invocation t adds v = t, t+256, ..., then a fixed
// shared-memory tree. Output red[b*11 + q].
#include "kernel_limits.h"
#include "project.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Pose { float pose[]; };  // [B,6]
layout(std430, binding = 1) readonly buffer Cam { float camera[]; };  // [B,3]
layout(std430, binding = 2) readonly buffer Shape { float S[]; };    // [B,V,3]
layout(std430, binding = 3) readonly buffer GX { float gX[]; };      // [B,V,3]
layout(std430, binding = 4) writeonly buffer Red { float red[]; };   // [B,AUFACE_PROJECT_SCRATCH_PER_IMAGE]
shared float part[256];
void main() {
  const uint b = gl_WorkGroupID.y, q = gl_WorkGroupID.x, t = gl_LocalInvocationID.x;
  const uint pq = 6u * b;
  const mat3 R = rotation(pose[pq], pose[pq + 1u], pose[pq + 2u]);
  const float s = pose[pq + 3u];
  const vec2 tr = vec2(pose[pq + 4u], pose[pq + 5u]);
  const vec3 cam = vec3(camera[3u * b], camera[3u * b + 1u], camera[3u * b + 2u]), c = vec3(p.cx, p.cy, p.cz);
  float acc = 0.0;
  for (uint v = t; v < p.V; v += 256u) {
    const uint o = (b * p.V + v) * 3u;
    const vec3 d = vec3(S[o], S[o + 1u], S[o + 2u]) - c;
    vec3 g = vec3(gX[o], gX[o + 1u], gX[o + 2u]);
    if (cam.x != 0.0) g = weak_gradient(R * d, s, tr, cam, g);
    if (q < 9u) {
      const uint i = q / 3u, j = q % 3u;
      acc += (i == 1u ? -g.y : g[i]) * d[j];
    } else {
      acc += g[q - 9u];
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
