#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of assemble.comp, step 1 of 3. With gS = dL/dS [B,V,3]:
//   e[b,m,v] = B_exp[m,v] . gS[b,v]      (the expression part, per vertex)
// and gS copied into the padded block layout gSp [B,Vp,3] (zeros past V) for step 2's vec4
// loads. Derivation of the whole backward (assemble.comp's forward):
//   dL/dbeta[b,n]    = sum_v B_id[n,v] . gS[b,v]                    (step 2)
//   G[b,k,m]         = sum_v W[k,v] e[b,m,v]                        (step 2)
//   dL/deta[b,k,m]   = alpha[b,k] G[b,k,m]                          (step 3)
//   dL/dalpha[b,k]   = sum_m eta[b,k,m] G[b,k,m]                    (step 3)
// since S[b,v] depends on eta[b,k,m] through alpha[b,k] W[k,v] B_exp[m,v].
// One invocation per (block of 4 vertices, image); e is [B,M,Vp], one vec4 per block.
#include "assemble.glsl"
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Bexp { vec4 bexp[]; };  // [M,Vp,3]
layout(std430, binding = 1) readonly buffer GS { float gS[]; };     // [B,V,3]
layout(std430, binding = 2) writeonly buffer E { vec4 e[]; };       // [B,M,Vp]
layout(std430, binding = 3) writeonly buffer GSp { vec4 gSp[]; };   // [B,Vp,3]
void main() {
  const uint b = gl_WorkGroupID.y, blk = gl_GlobalInvocationID.x, v0 = 4u * blk;
  const uint Vp = padded_vertices(p.V), Q = 3u * Vp / 4u;
  if (v0 >= Vp) return;
  const uint nf = 3u * min(4u, p.V - v0), g = b * 3u * p.V + 3u * v0;
  float g12[12];
  for (uint j = 0u; j < 12u; ++j) g12[j] = j < nf ? gS[g + j] : 0.0;
  const vec4 g0 = vec4(g12[0], g12[1], g12[2], g12[3]), g1 = vec4(g12[4], g12[5], g12[6], g12[7]),
             g2 = vec4(g12[8], g12[9], g12[10], g12[11]);
  gSp[b * Q + 3u * blk] = g0;
  gSp[b * Q + 3u * blk + 1u] = g1;
  gSp[b * Q + 3u * blk + 2u] = g2;
  for (uint m = 0u; m < p.M; ++m) {
    const uint o = m * Q + 3u * blk;
    e[(b * p.M + m) * (Vp / 4u) + blk] = gather_xyz(bexp[o] * g0, bexp[o + 1u] * g1, bexp[o + 2u] * g2);
  }
}
