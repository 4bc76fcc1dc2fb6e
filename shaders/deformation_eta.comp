#version 450
#extension GL_GOOGLE_include_directive : require
// L_G (Eq. 15), step 5: to eta, one workgroup per (image b, expression shape m):
//   geta[b,k,m] += sum_v B_exp[m](v) . gBau[b,k](v)
// with gBau already weighted by the mask W_k (step 3), since B_au[k] = W_k sum_m eta[k,m] B_exp[m].
// Eight AUs at a time share each load of B_exp[m](v). Fixed-order strided sums and a
// shared-memory tree: deterministic. Gradients ADDED.
#include "deformation.glsl"
#include "common.glsl"
layout(local_size_x = 128) in;
layout(std430, binding = 0) readonly buffer Bexp { float bexp[]; };   // [M,Vp,3]
layout(std430, binding = 1) readonly buffer GB { float gBau[]; };     // [B,K,Vp,3], masked
layout(std430, binding = 2) buffer GEt { float geta[]; };             // [B,K,M]
shared float part[8][128];
void main() {
  const uint j = flat_group_id();
  if (j >= p.B * p.M) return;  // uniform per workgroup
  const uint b = j / p.M, m = j % p.M, t = gl_LocalInvocationID.x;
  const uint Vp = padded_vertices(p.V), VB = 3u * Vp;
  for (uint k0 = 0u; k0 < p.K; k0 += 8u) {
    const uint nk = min(8u, p.K - k0);
    float acc[8];
    for (uint i = 0u; i < 8u; ++i) acc[i] = 0.0;
    for (uint v = t; v < p.V; v += 128u) {
      const vec3 e = vec3(bexp[m * VB + 3u * v], bexp[m * VB + 3u * v + 1u], bexp[m * VB + 3u * v + 2u]);
      for (uint i = 0u; i < nk; ++i) {
        const uint q = ((b * p.K + k0 + i) * Vp + v) * 3u;
        acc[i] += dot(e, vec3(gBau[q], gBau[q + 1u], gBau[q + 2u]));
      }
    }
    for (uint i = 0u; i < 8u; ++i) part[i][t] = acc[i];
    barrier();
    for (uint w = 64u; w > 0u; w >>= 1u) {
      if (t < w)
        for (uint i = 0u; i < 8u; ++i) part[i][t] += part[i][t + w];
      barrier();
    }
    if (t == 0u)
      for (uint i = 0u; i < nk; ++i) geta[(b * p.K + k0 + i) * p.M + m] += part[i][0];
    barrier();
  }
}
