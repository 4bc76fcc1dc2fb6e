#version 450
#extension GL_GOOGLE_include_directive : require
// Albedo (paper Eq. 2) and SH shading (Sec. 3.2), per vertex and image:
//   T[b,v,ch] = Tbar[v,ch] + sum_j delta[b,j] B_tex[j,v,ch]
//   C[b,v,ch] = T[b,v,ch] * sum_k gamma[b,ch,k] H_k(n[b,v])      (H: sh.glsl)
// One invocation per (block of 4 vertices, image): the albedo basis is read as 3 vec4 per
// mode and block (padded layout, sh.glsl), like the shape bases in assemble.comp.
#include "sh.glsl"
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Tm { float tmean[]; };   // [V,3]
layout(std430, binding = 1) readonly buffer Tb { vec4 tbasis[]; };   // [A,Vp,3]
layout(std430, binding = 2) readonly buffer Dl { float delta[]; };   // [B,A]
layout(std430, binding = 3) readonly buffer Gm { float gamma_[]; };  // [B,3,9]
layout(std430, binding = 4) readonly buffer Nr { float nrm[]; };     // [B,V,3]
layout(std430, binding = 5) writeonly buffer Co { float C[]; };      // [B,V,3]
void main() {
  const uint b = gl_WorkGroupID.y, blk = gl_GlobalInvocationID.x, v0 = 4u * blk;
  if (v0 >= p.V) return;
  const uint nf = 3u * min(4u, p.V - v0), Q = 3u * padded_vertices(p.V) / 4u;
  float m12[12];
  for (uint j = 0u; j < 12u; ++j) m12[j] = j < nf ? tmean[3u * v0 + j] : 0.0;
  vec4 t0 = vec4(m12[0], m12[1], m12[2], m12[3]), t1 = vec4(m12[4], m12[5], m12[6], m12[7]),
       t2 = vec4(m12[8], m12[9], m12[10], m12[11]);
  for (uint j = 0u; j < p.A; ++j) {
    const float d = delta[b * p.A + j];
    const uint q = j * Q + 3u * blk;
    t0 += d * tbasis[q];
    t1 += d * tbasis[q + 1u];
    t2 += d * tbasis[q + 2u];
  }
  const float T[12] = float[12](t0.x, t0.y, t0.z, t0.w, t1.x, t1.y, t1.z, t1.w, t2.x, t2.y, t2.z, t2.w);
  float g[27];
  for (uint k = 0u; k < 27u; ++k) g[k] = gamma_[b * 27u + k];
  for (uint r = 0u; r < 4u; ++r) {  // constant bound: T[] indices stay constants
    if (3u * r >= nf) continue;
    const uint o = (b * p.V + v0 + r) * 3u;
    float H[9];
    sh_basis(vec3(nrm[o], nrm[o + 1u], nrm[o + 2u]), H);
    for (uint ch = 0u; ch < 3u; ++ch) {
      float e = 0.0;
      for (uint k = 0u; k < 9u; ++k) e += g[9u * ch + k] * H[k];
      C[o + ch] = T[3u * r + ch] * e;
    }
  }
}
