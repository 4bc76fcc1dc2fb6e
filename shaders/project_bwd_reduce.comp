#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of project.comp, step 1 of 2: the gradient to the shape and the partial sums of the
// pose's reductions. With g = dL/dX = (gu, gv, gz) and g' = (gu, -gv, gz),
// X = s D R (S - c) + (tx, ty, 0) with D = diag(1, -1, 1), so
//   dL/dS[b,v]  = s R^T g'[b,v]                                         (this kernel)
//   M[b] = sum_v g'[b,v] (S[b,v] - c)^T (3 x 3),  dL/dR = s M,  dL/ds = sum_ij R_ij M_ij,
//   dL/dtx = sum_v gu,  dL/dty = sum_v gv                               (partials here)
//   dL/dangle = sum_ij (dL/dR)_ij (dR/dangle)_ij                        (step 2: pose)
// For a pinhole camera, g is first taken through the perspective factor (weak_gradient in
// project.glsl) and the same formulas apply to the result.
// Workgroup (c, b): chunk c of image b's vertices (AUFACE_PROJECT_CHUNKS(V) chunks of
// AUFACE_PROJECT_CHUNK(V) vertices); invocation t of 64 visits v = chunk start + t + 64 k in
// order and keeps the 11 sums (q < 9: M[q/3][q%3]; q = 9, 10: sum gu, sum gv) in registers,
// written to red[b][q][64 c + t]; step 2 adds them in index order (few partials: its loop is
// serial). No barriers (on lavapipe a group's barrier switches all of its invocations) and one
// pass over S and gX for all 11 sums.
#include "kernel_limits.h"
#include "project.glsl"
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Pose { float pose[]; };  // [B,6]
layout(std430, binding = 1) readonly buffer Cam { float camera[]; };  // [B,3]
layout(std430, binding = 2) readonly buffer Shape { float S[]; };    // [B,V,3]
layout(std430, binding = 3) readonly buffer GX { float gX[]; };      // [B,V,3]
layout(std430, binding = 4) writeonly buffer GS { float gS[]; };     // [B,V,3]
layout(std430, binding = 5) writeonly buffer Red { float red[]; };   // [B,AUFACE_PROJECT_SCRATCH_PER_IMAGE(V)]
void main() {
  const uint c = gl_WorkGroupID.x, b = gl_WorkGroupID.y, t = gl_LocalInvocationID.x;
  const uint pq = 6u * b;
  const mat3 R = rotation(pose[pq], pose[pq + 1u], pose[pq + 2u]);
  const float s = pose[pq + 3u];
  const vec2 tr = vec2(pose[pq + 4u], pose[pq + 5u]);
  const vec3 cam = vec3(camera[3u * b], camera[3u * b + 1u], camera[3u * b + 2u]), ctr = vec3(p.cx, p.cy, p.cz);
  const uint chunk = AUFACE_PROJECT_CHUNK(p.V), v0 = c * chunk, v1 = min(p.V, v0 + chunk);
  float acc[11];
  for (uint q = 0u; q < 11u; ++q) acc[q] = 0.0;
  for (uint k = 0u; k < chunk / 64u; ++k) {
    const uint v = v0 + 64u * k + t;
    if (v >= v1) break;
    const uint o = (b * p.V + v) * 3u;
    const vec3 d = vec3(S[o], S[o + 1u], S[o + 2u]) - ctr;
    vec3 g = vec3(gX[o], gX[o + 1u], gX[o + 2u]);
    if (cam.x != 0.0) g = weak_gradient(R * d, s, tr, cam, g);
    const vec3 gp = vec3(g.x, -g.y, g.z);
    const vec3 gs = s * (transpose(R) * gp);
    gS[o] = gs.x;
    gS[o + 1u] = gs.y;
    gS[o + 2u] = gs.z;
    for (uint i = 0u; i < 3u; ++i)
      for (uint j = 0u; j < 3u; ++j) acc[3u * i + j] += gp[i] * d[j];
    acc[9] += g.x;
    acc[10] += g.y;
  }
  const uint r = b * AUFACE_PROJECT_SCRATCH_PER_IMAGE(p.V) + 64u * c + t;
  for (uint q = 0u; q < 11u; ++q) red[r + q * AUFACE_PROJECT_PARTS(p.V)] = acc[q];
}
