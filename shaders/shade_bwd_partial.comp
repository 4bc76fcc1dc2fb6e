#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of shade.comp, pass 2 of 3 (derivation in shade_bwd_vertex.comp), as partial sums
// over chunks of vertices: invocation (o, c) streams chunk c's vertices in order for output
// o of the B * (A + 27) outputs and writes one partial; sum_rows adds the chunks in order
// (deterministic). Chunk length = ceil(V / chunks), chunks = the dispatch's y count.
//   o <  B*A: o = b*A + j          -> part_d[c][o] = sum_{v in c} B_tex[j,v] . gT[b,v]
//   o >= B*A: o - B*A = b*27 + 9 ch + k -> part_g[c][..] = sum_{v in c} q[b,v,ch] H_k(n[b,v])
// (One workgroup per output with a shared-memory tree, the earlier form, re-read each row
// with 256 strided invocations; the same change made the assembly backward 2.5x faster.)
// Dispatch: x = ceil(B*(A + 27) / 64), y = chunks.
#include "sh.glsl"
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Tb { float tbasis[]; };  // [A,V,3]
layout(std430, binding = 1) readonly buffer Nr { float nrm[]; };     // [B,V,3]
layout(std430, binding = 2) readonly buffer GT { float gT[]; };      // [B,V,3]
layout(std430, binding = 3) readonly buffer Q { float q[]; };        // [B,V,3]
layout(std430, binding = 4) writeonly buffer PD { float part_d[]; }; // [chunks, B*A]
layout(std430, binding = 5) writeonly buffer PG { float part_g[]; }; // [chunks, B*27]
void main() {
  const uint o = gl_GlobalInvocationID.x, c = gl_WorkGroupID.y;
  const uint BA = p.B * p.A, BG = p.B * 27u;
  if (o >= BA + BG) return;
  const uint chunk = (p.V + gl_NumWorkGroups.y - 1u) / gl_NumWorkGroups.y;
  const uint v0 = c * chunk, v1 = min(v0 + chunk, p.V);
  float acc = 0.0;
  if (o < BA) {
    const uint b = o / p.A, j = o % p.A, VV = 3u * p.V;
    for (uint i = 3u * v0; i < 3u * v1; ++i) acc += tbasis[j * VV + i] * gT[b * VV + i];
    part_d[c * BA + o] = acc;
  } else {
    const uint g = o - BA, b = g / 27u, ch = (g % 27u) / 9u, k = g % 9u;
    for (uint v = v0; v < v1; ++v) {
      const uint w = (b * p.V + v) * 3u;
      float H[9];
      sh_basis(vec3(nrm[w], nrm[w + 1u], nrm[w + 2u]), H);
      acc += q[w + ch] * H[k];
    }
    part_g[c * BG + g] = acc;
  }
}
