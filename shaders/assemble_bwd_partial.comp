#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of assemble.comp, step 1 of 2: partial sums over chunks of vertex blocks. With
// gS = dL/dS [B,V,3] and e[b,m,v] = B_exp[m,v] . gS[b,v] (never stored):
//   dL/dbeta[b,n]    = sum_v B_id[n,v] . gS[b,v]
//   G[b,k,m]         = sum_v W[k,v] e[b,m,v]
//   dL/deta[b,k,m]   = alpha[b,k] G[b,k,m]                          (step 2: coef)
//   dL/dalpha[b,k]   = sum_m eta[b,k,m] G[b,k,m]                    (step 2: coef)
// since S[b,v] depends on eta[b,k,m] through alpha[b,k] W[k,v] B_exp[m,v].
// Invocation (x, c, b) streams chunk c's 4-vertex blocks in order for RB = 4 basis rows of
// image b: identity rows n (-> part_beta[c][b N + n]) or expression rows m (-> the K partials
// part_G[c][(b K + k) M + m] at once), so each block's gS and masks are loaded once for
// 4 rows and each B_exp[m] block once for all AUs (on lavapipe every load, uniform or not,
// is a gather: what counts is the floats each invocation loads). Bases as vec4 in the padded
// layout (vertex_block.glsl). sum_rows then adds the chunks in order: deterministic
// (docs/render.md records the slower forms this replaced). Dispatch: x = ceil((ceil(N/4) + ceil(M/4)) / 64), y = chunks, z = B.
#include "vertex_block.glsl"
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Bid { vec4 bid[]; };    // [N,Vp,3]
layout(std430, binding = 1) readonly buffer Bexp { vec4 bexp[]; };  // [M,Vp,3]
layout(std430, binding = 2) readonly buffer Mask { vec4 mask[]; };  // [K,Vp]
layout(std430, binding = 3) readonly buffer GS { float gS[]; };     // [B,V,3]
layout(std430, binding = 4) writeonly buffer PB { float part_beta[]; };  // [chunks, B*N]
layout(std430, binding = 5) writeonly buffer PG { float part_G[]; };     // [chunks, B*K*M]
// AssemblePush (assemble.glsl) plus the chunk length in blocks of 4 vertices.
layout(push_constant) uniform Chunks { uint B, V, N, M, K, chunk; } q;
layout(constant_id = 0) const uint KS = 1u;  // = q.K

const uint RB = 4u;  // basis rows per invocation (register blocking: gS and the masks are reused RB times)

void main() {
  const uint x = gl_GlobalInvocationID.x, c = gl_WorkGroupID.y, b = gl_WorkGroupID.z;
  const uint nid = (q.N + RB - 1u) / RB, nexp = (q.M + RB - 1u) / RB;
  if (x >= nid + nexp) return;
  const uint Vp = padded_vertices(q.V), Q = 3u * Vp / 4u, blocks = Vp / 4u;
  const uint i0 = c * q.chunk, i1 = min(i0 + q.chunk, blocks), gs0 = b * 3u * q.V;
  const bool id_rows = x < nid;
  const uint r0 = RB * x - (id_rows ? 0u : RB * nid), nrows = id_rows ? q.N : q.M;
  uvec4 row;  // vec4 offsets of the RB = 4 rows (rows past the end re-read the last one, unstored)
  for (uint j = 0u; j < RB; ++j) row[j] = min(r0 + j, nrows - 1u) * Q;
  // Accumulators as vec4 over the 4 rows: acc[0] for identity rows, acc[k] for AU k.
  vec4 acc[KS];
  for (uint k = 0u; k < KS; ++k) acc[k] = vec4(0.0);
  for (uint i = i0; i < i1; ++i) {
    // The block's gS (zeros past V).
    const uint nf = 3u * min(4u, q.V - 4u * i);
    float g[12];
    for (uint j = 0u; j < 12u; ++j) g[j] = j < nf ? gS[gs0 + 12u * i + j] : 0.0;
    vec4 g0, g1, g2;
    block_vec4(g, g0, g1, g2);
    vec4 d;  // per row: id rows B_id . gS summed over the block; expression rows: per vertex e
    mat4 e;  // column j: row j's e[b,m,v] for the block's 4 vertices
    for (uint j = 0u; j < RB; ++j) {
      const uint o = row[j] + 3u * i;
      if (id_rows) {
        d[j] = dot(bid[o], g0) + dot(bid[o + 1u], g1) + dot(bid[o + 2u], g2);
      } else {
        e[j] = gather_xyz(bexp[o] * g0, bexp[o + 1u] * g1, bexp[o + 2u] * g2);
      }
    }
    if (id_rows) {
      acc[0] += d;
    } else {
      for (uint k = 0u; k < KS; ++k) acc[k] += mask[k * blocks + i] * e;  // row vector w^T e: 4 dots
    }
  }
  for (uint j = 0u; j < RB; ++j) {  // constant bounds: every array index stays a constant
    if (r0 + j >= nrows) continue;
    if (id_rows) {
      part_beta[c * q.B * q.N + b * q.N + r0 + j] = acc[0][j];
    } else {
      for (uint k = 0u; k < KS; ++k) part_G[c * q.B * KS * q.M + (b * KS + k) * q.M + r0 + j] = acc[k][j];
    }
  }
}
