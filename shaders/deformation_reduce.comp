#version 450
#extension GL_GOOGLE_include_directive : require
// L_G (Eq. 15), step 4: to beta, one workgroup per output:
//   gbeta[b,n] += sum_i B_id[n,i] gSneu[b,i]   (i over 3V; S_neu = mean + B_id beta)
// Fixed-order strided sums and a shared-memory tree: deterministic. Gradients ADDED. (The eta
// gradient, sum_v W_k(v) B_exp[m](v) . gBau[b,k](v), is a split-K GEMM on the host side.)
#include "deformation.glsl"
#include "common.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Bid { float bid[]; };     // [N,Vp,3]
layout(std430, binding = 1) readonly buffer GS { float gSneu[]; };    // [B,V,3]
layout(std430, binding = 2) buffer GBe { float gbeta[]; };            // [B,N]
shared float part[256];
void main() {
  const uint rows = p.N;
  const uint j = flat_group_id();
  if (j >= p.B * rows) return;
  const uint b = j / rows, r = j % rows, t = gl_LocalInvocationID.x, VV = 3u * p.V;
  const uint Vp = padded_vertices(p.V), VB = 3u * Vp;  // the bases' mode stride
  float acc = 0.0;
  for (uint i = t; i < VV; i += 256u) acc += bid[r * VB + i] * gSneu[b * VV + i];
  part[t] = acc;
  barrier();
  for (uint w = 128u; w > 0u; w >>= 1u) {
    if (t < w) part[t] += part[t + w];
    barrier();
  }
  if (t == 0u) gbeta[b * p.N + r] += part[0];
}
