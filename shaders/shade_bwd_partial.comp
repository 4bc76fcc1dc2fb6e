#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of shade.comp, pass 2 of 3 (derivation in shade_bwd_vertex.comp), as partial sums
// over chunks of vertices: invocation (o, c) streams chunk c's vertices in order for output
// o of the B * (A + 27) outputs and writes one partial; sum_rows adds the chunks in order
// (deterministic). Chunks are of 4-vertex blocks: ceil(Vp / 4 / chunks) blocks each, chunks
// = the dispatch's y count; the delta part reads the basis and gT as vec4 (padded layout).
//   o <  B*A: o = b*A + j          -> part_d[c][o] = sum_{v in c} B_tex[j,v] . gT[b,v]
//   o >= B*A: o - B*A = b*27 + 9 ch + k -> part_g[c][..] = sum_{v in c} q[b,v,ch] H_k(n[b,v])
// (One workgroup per output with a shared-memory tree, the earlier form, re-read each row
// with 256 strided invocations; the same change made the assembly backward 2.5x faster.)
// Dispatch: x = ceil(B*(A + 27) / 64), y = chunks.
#include "sh.glsl"
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Tb { vec4 tbasis[]; };   // [A,Vp,3]
layout(std430, binding = 1) readonly buffer Nr { float nrm[]; };     // [B,V,3]
layout(std430, binding = 2) readonly buffer GT { vec4 gT[]; };       // [B,Vp,3]
layout(std430, binding = 3) readonly buffer Q { float q[]; };        // [B,V,3]
layout(std430, binding = 4) writeonly buffer PD { float part_d[]; }; // [chunks, B*A]
layout(std430, binding = 5) writeonly buffer PG { float part_g[]; }; // [chunks, B*27]
void main() {
  const uint o = gl_GlobalInvocationID.x, c = gl_WorkGroupID.y;
  const uint BA = p.B * p.A, BG = p.B * 27u;
  if (o >= BA + BG) return;
  const uint blocks = padded_vertices(p.V) / 4u, Q = 3u * blocks;
  const uint chunk = (blocks + gl_NumWorkGroups.y - 1u) / gl_NumWorkGroups.y;
  const uint i0 = c * chunk, i1 = min(i0 + chunk, blocks);
  float acc = 0.0;
  if (o < BA) {
    const uint b = o / p.A, j = o % p.A;
    for (uint i = 3u * i0; i < 3u * i1; ++i) acc += dot(tbasis[j * Q + i], gT[b * Q + i]);
    part_d[c * BA + o] = acc;
  } else {
    const uint g = o - BA, b = g / 27u, ch = (g % 27u) / 9u, k = g % 9u;
    for (uint v = 4u * i0; v < min(4u * i1, p.V); ++v) {
      const uint w = (b * p.V + v) * 3u;
      float H[9];
      sh_basis(vec3(nrm[w], nrm[w + 1u], nrm[w + 2u]), H);
      acc += q[w + ch] * H[k];
    }
    part_g[c * BG + g] = acc;
  }
}
