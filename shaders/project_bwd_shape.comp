#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of project.comp, step 1 of 3: gradient to the shape.
// Derivation: with g = dL/dX = (gu, gv, gz) and g' = (gu, -gv, gz),
// X = s D R (S - c) + (tx, ty, 0) with D = diag(1, -1, 1), so
//   dL/dS[b,v]  = s R^T g'[b,v]                                         (this kernel)
//   M[b] = sum_v g'[b,v] (S[b,v] - c)^T (3 x 3),  dL/dR = s M,  dL/ds = sum_ij R_ij M_ij,
//   dL/dtx = sum_v gu,  dL/dty = sum_v gv                               (step 2: reductions)
//   dL/dangle = sum_ij (dL/dR)_ij (dR/dangle)_ij                        (step 3)
// For a pinhole camera, g is first taken through the perspective factor (weak_gradient in
// project.glsl) and the same formulas apply to the result.
#include "project.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Pose { float pose[]; };  // [B,6]
layout(std430, binding = 1) readonly buffer Cam { float camera[]; };  // [B,3]
layout(std430, binding = 2) readonly buffer Shape { float S[]; };    // [B,V,3]
layout(std430, binding = 3) readonly buffer GX { float gX[]; };      // [B,V,3]
layout(std430, binding = 4) writeonly buffer GS { float gS[]; };     // [B,V,3]
void main() {
  const uint b = gl_WorkGroupID.y, v = gl_GlobalInvocationID.x;
  if (v >= p.V) return;
  const uint q = 6u * b;
  const mat3 R = rotation(pose[q], pose[q + 1u], pose[q + 2u]);
  const uint o = (b * p.V + v) * 3u;
  const float s = pose[q + 3u];
  const vec3 cam = vec3(camera[3u * b], camera[3u * b + 1u], camera[3u * b + 2u]);
  vec3 w = vec3(gX[o], gX[o + 1u], gX[o + 2u]);
  if (cam.x != 0.0)
    w = weak_gradient(R * (vec3(S[o], S[o + 1u], S[o + 2u]) - vec3(p.cx, p.cy, p.cz)), s,
                      vec2(pose[q + 4u], pose[q + 5u]), cam, w);
  const vec3 g = s * (transpose(R) * vec3(w.x, -w.y, w.z));
  gS[o] = g.x;
  gS[o + 1u] = g.y;
  gS[o + 2u] = g.z;
}
