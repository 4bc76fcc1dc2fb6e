#version 450
#extension GL_GOOGLE_include_directive : require
// L_G (Eq. 15), step 2: per (triangle t, AU k, image b):
//   G = F(S_neu + B_au[k]) F(S_neu)^-1, D = G - G0[k,t] (the template's, precomputed),
//   term = lambda / (B T) sqrt(|D|_F^2 + 1e-12)   (summed over triangles and AUs: the loss)
// Backward: Gh = dL/dG = lambda / (B T) D / |D|, and since dG = dF_def F_src^-1 - G dF_src F_src^-1,
//   dL/dF_def = Gh F_src^-T,  dL/dF_src = -G^T Gh F_src^-T,
// then through the frames to the 3 vertices (deformation.glsl). The 6 vertex gradients (deformed a, b, c;
// source a, b, c) go to grad[((b K + k) T + t) * 6 + i]; step 3 gathers them per vertex.
// Degenerate source triangles (|det F_src| < 1e-12) contribute nothing.
#include "deformation.glsl"
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Sn { float Sneu[]; };     // [B,V,3]
layout(std430, binding = 1) readonly buffer Ba { float Bau[]; };      // [B,K,V,3]
layout(std430, binding = 2) readonly buffer Tri { uint tri[]; };      // [T,3]
layout(std430, binding = 3) readonly buffer G0b { float G0[]; };      // [K,T,9] column-major 3x3
layout(std430, binding = 4) writeonly buffer Te { float terms[]; };   // [B*K*T]
layout(std430, binding = 5) writeonly buffer Gr { vec4 grad[]; };     // [B*K*T*6] (xyz, 0)
vec3 sneu(uint b, uint v) { const uint o = (b * p.V + v) * 3u; return vec3(Sneu[o], Sneu[o + 1u], Sneu[o + 2u]); }
vec3 bau(uint b, uint k, uint v) { const uint o = ((b * p.K + k) * p.V + v) * 3u; return vec3(Bau[o], Bau[o + 1u], Bau[o + 2u]); }
void main() {
  const uint t = gl_GlobalInvocationID.x, k = gl_WorkGroupID.y, b = gl_WorkGroupID.z;
  if (t >= p.T) return;
  const uint idx = (b * p.K + k) * p.T + t;
  const uint i0 = tri[3u * t], i1 = tri[3u * t + 1u], i2 = tri[3u * t + 2u];
  const vec3 a = sneu(b, i0), bb = sneu(b, i1), c = sneu(b, i2);
  const vec3 da = a + bau(b, k, i0), db = bb + bau(b, k, i1), dc = c + bau(b, k, i2);
  const mat3 Fs = dg_frame(a, bb, c), Fd = dg_frame(da, db, dc);
  for (uint i = 0u; i < 6u; ++i) grad[idx * 6u + i] = vec4(0.0);
  if (abs(determinant(Fs)) < 1e-12) {
    terms[idx] = 0.0;
    return;
  }
  const mat3 Fsi = inverse(Fs);
  const mat3 G = Fd * Fsi;
  const uint g0 = (k * p.T + t) * 9u;
  const mat3 T0 = mat3(G0[g0], G0[g0 + 1u], G0[g0 + 2u], G0[g0 + 3u], G0[g0 + 4u], G0[g0 + 5u], G0[g0 + 6u], G0[g0 + 7u], G0[g0 + 8u]);
  const mat3 D = G - T0;
  const float nrm = sqrt(dot(D[0], D[0]) + dot(D[1], D[1]) + dot(D[2], D[2]) + 1e-12);
  const float scale = p.lambda / (float(p.B) * float(p.T));
  terms[idx] = scale * nrm;
  const mat3 Gh = (scale / nrm) * D;
  const mat3 gFd = Gh * transpose(Fsi), gFs = -transpose(G) * Gh * transpose(Fsi);
  vec3 ga, gb, gc;
  dg_frame_grad(da, db, dc, gFd, ga, gb, gc);
  grad[idx * 6u] = vec4(ga, 0.0);
  grad[idx * 6u + 1u] = vec4(gb, 0.0);
  grad[idx * 6u + 2u] = vec4(gc, 0.0);
  dg_frame_grad(a, bb, c, gFs, ga, gb, gc);
  grad[idx * 6u + 3u] = vec4(ga, 0.0);
  grad[idx * 6u + 4u] = vec4(gb, 0.0);
  grad[idx * 6u + 5u] = vec4(gc, 0.0);
}
