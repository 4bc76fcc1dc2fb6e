#version 450
#extension GL_GOOGLE_include_directive : require
// Albedo (paper Eq. 2) and SH shading (Sec. 3.2), per vertex and image:
//   T[b,v,ch] = Tbar[v,ch] + sum_j delta[b,j] B_tex[j,v,ch]
//   C[b,v,ch] = T[b,v,ch] * sum_k gamma[b,ch,k] H_k(n[b,v])      (H: sh.glsl)
// One invocation per (block of 4 vertices, image): the albedo basis is read as 3 vec4 per
// mode and block (padded layout, sh.glsl), like the shape bases in assemble.comp.
#include "sh.glsl"
#include "albedo.glsl"
layout(local_size_x = 64) in;
layout(std430, binding = 3) readonly buffer Gm { float gamma_[]; };  // [B,3,9]
layout(std430, binding = 4) readonly buffer Nr { float nrm[]; };     // [B,V,3]
layout(std430, binding = 5) writeonly buffer Co { float C[]; };      // [B,V,3]
void main() {
  const uint b = gl_WorkGroupID.y, blk = gl_GlobalInvocationID.x, v0 = 4u * blk;
  if (v0 >= p.V) return;
  const uint nv = min(4u, p.V - v0);
  vec4 t0, t1, t2;
  albedo_block(b, blk, t0, t1, t2);
  float g[27];
  for (uint k = 0u; k < 27u; ++k) g[k] = gamma_[b * 27u + k];
  for (uint r = 0u; r < nv; ++r) {  // runtime trip count: the body is compiled once
    const uint o = (b * p.V + v0 + r) * 3u;
    const vec3 T = vertex_of(t0, t1, t2, r);
    float H[9];
    sh_basis(vec3(nrm[o], nrm[o + 1u], nrm[o + 2u]), H);
    for (uint ch = 0u; ch < 3u; ++ch) {
      float e = 0.0;
      for (uint k = 0u; k < 9u; ++k) e += g[9u * ch + k] * H[k];
      C[o + ch] = T[ch] * e;
    }
  }
}
