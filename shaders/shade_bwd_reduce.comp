#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of shade.comp, pass 2 of 2 (derivation in shade_bwd_vertex.comp): one workgroup
// per output j of image b over A + 27 rows:
//   j < A:           gdelta[b,j]     = sum_i B_tex[j,i] gT[b,i]        (i over V*3)
//   j = A + 9 ch + k: ggamma[b,ch,k] = sum_v q[b,v,ch] H_k(n[b,v])
// Fixed order (strided per invocation, then a shared-memory tree): deterministic.
#include "sh.glsl"
#include "common.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Tb { float tbasis[]; };  // [A,V,3]
layout(std430, binding = 1) readonly buffer Nr { float nrm[]; };     // [B,V,3]
layout(std430, binding = 2) readonly buffer GT { float gT[]; };      // [B,V,3]
layout(std430, binding = 3) readonly buffer Q { float q[]; };        // [B,V,3]
layout(std430, binding = 4) writeonly buffer GD { float gdelta[]; }; // [B,A]
layout(std430, binding = 5) writeonly buffer GG { float ggamma[]; }; // [B,3,9]
shared float part[256];
void main() {
  const uint rows = p.A + 27u;
  const uint j = flat_group_id();
  if (j >= p.B * rows) return;
  const uint b = j / rows, r = j % rows, t = gl_LocalInvocationID.x, VV = 3u * p.V;
  float acc = 0.0;
  if (r < p.A) {
    for (uint i = t; i < VV; i += 256u) acc += tbasis[r * VV + i] * gT[b * VV + i];
  } else {
    const uint ch = (r - p.A) / 9u, k = (r - p.A) % 9u;
    for (uint v = t; v < p.V; v += 256u) {
      const uint o = (b * p.V + v) * 3u;
      float H[9];
      sh_basis(vec3(nrm[o], nrm[o + 1u], nrm[o + 2u]), H);
      acc += q[o + ch] * H[k];
    }
  }
  part[t] = acc;
  barrier();
  for (uint w = 128u; w > 0u; w >>= 1u) {
    if (t < w) part[t] += part[t + w];
    barrier();
  }
  if (t == 0u) {
    if (r < p.A) gdelta[b * p.A + r] = part[0];
    else ggamma[b * 27u + (r - p.A)] = part[0];
  }
}
