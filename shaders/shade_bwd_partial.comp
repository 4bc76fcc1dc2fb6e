#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of shade.comp, pass 2 of 3 (derivation in shade_bwd_vertex.comp), as partial sums
// over chunks of 4-vertex blocks: invocation (x, c, b) streams chunk c's blocks in order for
// image b and writes its partials; sum_rows adds the chunks in order (deterministic). As in
// the assembly backward, each invocation owns several outputs so the per-block data it loads
// (on lavapipe every load is a gather) serves all of them:
//   x <  ceil(A/4): albedo rows j = 4x .. 4x+3 -> part_d[c][b*A + j] = sum_{v in c} B_tex[j,v] . gT[b,v]
//                   (a per-channel basis, sh.glsl: fields f = 3x .. 3x+2, x < ceil(A/9), the
//                   9 modes 3f + ch: sum_{v in c} E[f,v] gT[b,v,ch])
//   x =  ceil(A/4) + ch (ch < 3): the 9 lighting outputs of channel ch
//                   -> part_g[c][b*27 + 9 ch + k] = sum_{v in c} q[b,v,ch] H_k(n[b,v])
// Chunks: ceil(Vp / 4 / chunks) blocks, chunks = the dispatch's y count. The basis and gT
// are vec4 in the padded layout (sh.glsl). Dispatch: x = ceil((ceil(A/4) + 3) / 64) (per
// channel: ceil(A/9) + 3), y = chunks, z = B.
#include "sh.glsl"
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Tb { vec4 tbasis[]; };   // [A,Vp,3] or [A/3,Vp]
layout(std430, binding = 1) readonly buffer Nr { float nrm[]; };     // [B,V,3]
layout(std430, binding = 2) readonly buffer GT { vec4 gT[]; };       // [B,Vp,3]
layout(std430, binding = 3) readonly buffer Qi { float q[]; };       // [B,V,3]
layout(std430, binding = 4) writeonly buffer PD { float part_d[]; }; // [chunks, B*A]
layout(std430, binding = 5) writeonly buffer PG { float part_g[]; }; // [chunks, B*27]
const uint RB = 4u;  // albedo rows per invocation
void main() {
  const uint x = gl_GlobalInvocationID.x, c = gl_WorkGroupID.y, b = gl_WorkGroupID.z;
  const uint nalb = p.per_channel != 0u ? (p.A + 8u) / 9u : (p.A + RB - 1u) / RB;
  if (x >= nalb + 3u) return;
  const uint blocks = padded_vertices(p.V) / 4u, Q = 3u * blocks;
  const uint chunk = (blocks + gl_NumWorkGroups.y - 1u) / gl_NumWorkGroups.y;
  const uint i0 = c * chunk, i1 = min(i0 + chunk, blocks);
  float acc[9];
  for (uint k = 0u; k < 9u; ++k) acc[k] = 0.0;
  if (x < nalb && p.per_channel != 0u) {
    const uint F = p.A / 3u, f0 = 3u * x, Q1 = blocks;
    uint row[3];  // fields past F re-read the last one and are not stored
    for (uint j = 0u; j < 3u; ++j) row[j] = min(f0 + j, F - 1u) * Q1;
    for (uint i = i0; i < i1; ++i) {
      const vec4 g0 = gT[b * Q + 3u * i], g1 = gT[b * Q + 3u * i + 1u], g2 = gT[b * Q + 3u * i + 2u];
      // the block's gradient per channel, over its 4 vertices
      const vec4 c0 = vec4(g0.x, g0.w, g1.z, g2.y), c1 = vec4(g0.y, g1.x, g1.w, g2.z), c2 = vec4(g0.z, g1.y, g2.x, g2.w);
      for (uint j = 0u; j < 3u; ++j) {
        const vec4 e = tbasis[row[j] + i];
        acc[3u * j] += dot(e, c0);
        acc[3u * j + 1u] += dot(e, c1);
        acc[3u * j + 2u] += dot(e, c2);
      }
    }
    for (uint j = 0u; j < 9u; ++j)
      if (3u * f0 + j < p.A) part_d[c * p.B * p.A + b * p.A + 3u * f0 + j] = acc[j];
  } else if (x < nalb) {
    const uint r0 = RB * x;
    uint row[RB];  // rows past A re-read the last one and are not stored
    for (uint j = 0u; j < RB; ++j) row[j] = min(r0 + j, p.A - 1u) * Q;
    for (uint i = i0; i < i1; ++i) {
      const vec4 g0 = gT[b * Q + 3u * i], g1 = gT[b * Q + 3u * i + 1u], g2 = gT[b * Q + 3u * i + 2u];
      for (uint j = 0u; j < RB; ++j)
        acc[j] += dot(tbasis[row[j] + 3u * i], g0) + dot(tbasis[row[j] + 3u * i + 1u], g1) +
                  dot(tbasis[row[j] + 3u * i + 2u], g2);
    }
    for (uint j = 0u; j < RB; ++j)  // constant bound: acc[] indices stay constants
      if (r0 + j < p.A) part_d[c * p.B * p.A + b * p.A + r0 + j] = acc[j];
  } else {
    const uint ch = x - nalb;
    for (uint v = 4u * i0; v < min(4u * i1, p.V); ++v) {
      const uint w = (b * p.V + v) * 3u;
      float H[9];
      sh_basis(vec3(nrm[w], nrm[w + 1u], nrm[w + 2u]), H);
      const float qv = q[w + ch];
      for (uint k = 0u; k < 9u; ++k) acc[k] += qv * H[k];
    }
    for (uint k = 0u; k < 9u; ++k) part_g[c * p.B * 27u + b * 27u + 9u * ch + k] = acc[k];
  }
}
