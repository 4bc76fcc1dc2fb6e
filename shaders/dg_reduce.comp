#version 450
#extension GL_GOOGLE_include_directive : require
// L_G (Eq. 15), step 4: to the coefficients, one workgroup per output, rows per image
// N + K M:   r < N:          gbeta[b,n]  += sum_i B_id[n,i] gSneu[b,i]                (i over 3V)
//            r = N + k M + m: geta[b,k,m] += sum_v W_k(v) B_exp[m](v) . gBau[b,k](v)
// (B_au[k] = W_k sum_m eta[k,m] B_exp[m]; S_neu = mean + B_id beta.) Fixed-order strided sums
// and a shared-memory tree: deterministic. Gradients ADDED.
#include "dg.glsl"
#include "common.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Bid { float bid[]; };     // [N,Vp,3]
layout(std430, binding = 1) readonly buffer Bexp { float bexp[]; };   // [M,Vp,3]
layout(std430, binding = 2) readonly buffer Mask { float mask[]; };   // [K,Vp]
layout(std430, binding = 3) readonly buffer GS { float gSneu[]; };    // [B,V,3]
layout(std430, binding = 4) readonly buffer GB { float gBau[]; };     // [B,K,V,3]
layout(std430, binding = 5) buffer GBe { float gbeta[]; };            // [B,N]
layout(std430, binding = 6) buffer GEt { float geta[]; };             // [B,K,M]
shared float part[256];
void main() {
  const uint rows = p.N + p.K * p.M;
  const uint j = flat_group_id();
  if (j >= p.B * rows) return;
  const uint b = j / rows, r = j % rows, t = gl_LocalInvocationID.x, VV = 3u * p.V;
  const uint Vp = padded_vertices(p.V), VB = 3u * Vp;  // the bases' mode stride
  float acc = 0.0;
  if (r < p.N) {
    for (uint i = t; i < VV; i += 256u) acc += bid[r * VB + i] * gSneu[b * VV + i];
  } else {
    const uint k = (r - p.N) / p.M, m = (r - p.N) % p.M;
    for (uint v = t; v < p.V; v += 256u) {
      const uint q = ((b * p.K + k) * p.V + v) * 3u;
      acc += mask[k * Vp + v] * (bexp[m * VB + 3u * v] * gBau[q] + bexp[m * VB + 3u * v + 1u] * gBau[q + 1u] +
                                 bexp[m * VB + 3u * v + 2u] * gBau[q + 2u]);
    }
  }
  part[t] = acc;
  barrier();
  for (uint w = 128u; w > 0u; w >>= 1u) {
    if (t < w) part[t] += part[t + w];
    barrier();
  }
  if (t == 0u) {
    if (r < p.N) gbeta[b * p.N + r] += part[0];
    else geta[b * p.K * p.M + (r - p.N)] += part[0];
  }
}
