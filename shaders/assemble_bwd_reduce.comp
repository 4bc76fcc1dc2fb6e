#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of assemble.comp, step 2 of 3 (derivation in assemble_bwd_project.comp):
// one workgroup per output, j = flat group id over B * (N + K*M):
//   j = b*(N + K*M) + n          -> gbeta[b,n] = sum_i B_id[n,i] gS[b,i]   (i over V*3)
//   j = b*(N + K*M) + N + k*M + m -> G[b,k,m]  = sum_v W[k,v] e[b,m,v]
// Deterministic: invocation t sums i = t, t+256, ... in order, then a fixed shared-memory
// tree (w = 128 ... 1) adds the 256 partial sums.
#include "assemble.glsl"
#include "common.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Bid { float bid[]; };    // [N,V,3]
layout(std430, binding = 1) readonly buffer Mask { float mask[]; };  // [K,V]
layout(std430, binding = 2) readonly buffer GS { float gS[]; };      // [B,V,3]
layout(std430, binding = 3) readonly buffer E { float e[]; };        // [B,M,V]
layout(std430, binding = 4) writeonly buffer GBeta { float gbeta[]; };  // [B,N]
layout(std430, binding = 5) writeonly buffer GG { float G[]; };         // [B,K,M]
shared float part[256];
void main() {
  const uint rows = p.N + p.K * p.M;
  const uint j = flat_group_id();
  if (j >= p.B * rows) return;
  const uint b = j / rows, r = j % rows, t = gl_LocalInvocationID.x;
  float acc = 0.0;
  if (r < p.N) {
    const uint VV = p.V * 3u;
    for (uint i = t; i < VV; i += 256u) acc += bid[r * VV + i] * gS[b * VV + i];
  } else {
    const uint k = (r - p.N) / p.M, m = (r - p.N) % p.M;
    for (uint v = t; v < p.V; v += 256u) acc += mask[k * p.V + v] * e[(b * p.M + m) * p.V + v];
  }
  part[t] = acc;
  barrier();
  for (uint w = 128u; w > 0u; w >>= 1u) {
    if (t < w) part[t] += part[t + w];
    barrier();
  }
  if (t == 0u) {
    if (r < p.N) gbeta[b * p.N + r] = part[0];
    else G[b * p.K * p.M + (r - p.N)] = part[0];
  }
}
