#version 450
#extension GL_GOOGLE_include_directive : require
// Shape assembly, paper Eq. 3, 5, 6, for a batch of images b:
//   S[b,v] = mean[v] + sum_n beta[b,n] B_id[n,v] + sum_k alpha[b,k] B_au[b,k][v]
//   B_au[b,k][v] = sum_m eta[b,k,m] W[k,v] B_exp[m,v]
// W[k,v] is a scalar per vertex, so the AU part factors per vertex as
//   sum_m c[b,m,v] B_exp[m,v],  c[b,m,v] = sum_k (alpha[b,k] eta[b,k,m]) W[k,v],
// and B_au is never materialised. One invocation per (block of 4 vertices, IB images):
// x = block, y = image group. The bases are read as vec4 in the padded layout (assemble.glsl):
// on lavapipe every load instruction is a per-lane gather, so 3 vec4 loads serve 4 vertices
// (docs/render.md, "Kernel design history").
// a[m,k] = alpha[b,k] eta[b,k,m] is staged in shared memory as vec4 over k ([m][k/4]); the
// block's masks sit in registers as one vec4 (over its 4 vertices) per AU. K is a
// specialisation constant (constant_id 0, = the push constant K) so the k loops unroll.
#include "assemble.glsl"
#include "kernel_limits.h"
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Mean { float mean_[]; };   // [V,3]
layout(std430, binding = 1) readonly buffer Bid { vec4 bid[]; };       // [N,Vp,3]
layout(std430, binding = 2) readonly buffer Bexp { vec4 bexp[]; };     // [M,Vp,3]
layout(std430, binding = 3) readonly buffer Mask { vec4 mask[]; };     // [K,Vp]
layout(std430, binding = 4) readonly buffer Beta { float beta[]; };    // [B,N]
layout(std430, binding = 5) readonly buffer Eta { float eta[]; };      // [B,K,M]
layout(std430, binding = 6) readonly buffer Alpha { float alpha[]; };  // [B,K]
layout(std430, binding = 7) writeonly buffer Shape { float S[]; };     // [B,V,3]

layout(constant_id = 0) const uint KS = 1u;
// Images per invocation (constant_id 1): with IB > 1 each basis load serves IB images (the
// host picks 4 for batches of 4 or more, 1 otherwise: images past B would be wasted work).
layout(constant_id = 1) const uint IB = 1u;
const uint K4 = (KS + 3u) / 4u;
const uint AMK = AUFACE_ASSEMBLE_AMK_VEC4(IB);  // the host checks M K4 against it
shared vec4 a_mk[AMK];                          // [IB][M][K4]

void main() {
  const uint b0 = IB * gl_WorkGroupID.y, blk = gl_GlobalInvocationID.x, v0 = 4u * blk;
  const uint per = p.M * K4 * 4u;  // floats of a_mk per image
  for (uint i = gl_LocalInvocationID.x; i < IB * per; i += 64u) {
    const uint ib = i / per, m = (i % per) / (K4 * 4u), k = i % (K4 * 4u), b = min(b0 + ib, p.B - 1u);
    a_mk[i / 4u][i % 4u] = k < KS ? alpha[b * KS + k] * eta[(b * KS + k) * p.M + m] : 0.0;
  }
  barrier();
  if (v0 >= p.V) return;
  const uint nf = 3u * min(4u, p.V - v0);  // floats of this block inside the mesh
  const uint Vp = padded_vertices(p.V), Q = 3u * Vp / 4u, VV = 3u * p.V;
  uint bb[IB];  // images past B redo the last one and are not stored
  for (uint ib = 0u; ib < IB; ++ib) bb[ib] = min(b0 + ib, p.B - 1u);
  float m12[12];
  for (uint j = 0u; j < 12u; ++j) m12[j] = j < nf ? mean_[3u * v0 + j] : 0.0;
  vec4 s[3u * IB];
  block_vec4(m12, s[0], s[1], s[2]);
  for (uint ib = 1u; ib < IB; ++ib) {
    s[3u * ib] = s[0];
    s[3u * ib + 1u] = s[1];
    s[3u * ib + 2u] = s[2];
  }
  for (uint n = 0u; n < p.N; ++n) {
    const uint o = n * Q + 3u * blk;
    const vec4 q0 = bid[o], q1 = bid[o + 1u], q2 = bid[o + 2u];
    for (uint ib = 0u; ib < IB; ++ib) {
      const float bn = beta[bb[ib] * p.N + n];
      s[3u * ib] += bn * q0;
      s[3u * ib + 1u] += bn * q1;
      s[3u * ib + 2u] += bn * q2;
    }
  }
  vec4 w[K4 * 4u];
  for (uint k = 0u; k < K4 * 4u; ++k) w[k] = k < KS ? mask[k * (Vp / 4u) + blk] : vec4(0.0);
  for (uint m = 0u; m < p.M; ++m) {
    const uint o = m * Q + 3u * blk;
    const vec4 q0 = bexp[o], q1 = bexp[o + 1u], q2 = bexp[o + 2u];
    for (uint ib = 0u; ib < IB; ++ib) {
      vec4 c = vec4(0.0);  // c[b,m,v] for the block's 4 vertices
      for (uint q = 0u; q < K4; ++q) {
        const vec4 a = a_mk[(ib * p.M + m) * K4 + q];
        c += a.x * w[4u * q] + a.y * w[4u * q + 1u] + a.z * w[4u * q + 2u] + a.w * w[4u * q + 3u];
      }
      s[3u * ib] += spread0(c) * q0;
      s[3u * ib + 1u] += spread1(c) * q1;
      s[3u * ib + 2u] += spread2(c) * q2;
    }
  }
  // Loops with constant bounds and guards inside, so every array index is a constant (a
  // dynamic index would put the arrays in scratch memory: slower code, slower compiles).
  for (uint ib = 0u; ib < IB; ++ib) {
    if (b0 + ib >= p.B) continue;
    const vec4 s0 = s[3u * ib], s1 = s[3u * ib + 1u], s2 = s[3u * ib + 2u];
    const float s12[12] = float[12](s0.x, s0.y, s0.z, s0.w, s1.x, s1.y, s1.z, s1.w, s2.x, s2.y, s2.z, s2.w);
    const uint out_o = (b0 + ib) * VV + 3u * v0;
    for (uint j = 0u; j < 12u; ++j)
      if (j < nf) S[out_o + j] = s12[j];
  }
}
