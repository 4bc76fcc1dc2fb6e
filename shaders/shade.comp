#version 450
#extension GL_GOOGLE_include_directive : require
// Albedo (paper Eq. 2) and SH shading (Sec. 3.2), per vertex and image:
//   T[b,v,ch] = Tbar[v,ch] + sum_j delta[b,j] B_tex[j,v,ch]
//   C[b,v,ch] = T[b,v,ch] * sum_k gamma[b,ch,k] H_k(n[b,v])      (H: sh.glsl)
// One invocation per (vertex, image).
#include "sh.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Tm { float tmean[]; };   // [V,3]
layout(std430, binding = 1) readonly buffer Tb { float tbasis[]; };  // [A,V,3]
layout(std430, binding = 2) readonly buffer Dl { float delta[]; };   // [B,A]
layout(std430, binding = 3) readonly buffer Gm { float gamma_[]; };  // [B,3,9]
layout(std430, binding = 4) readonly buffer Nr { float nrm[]; };     // [B,V,3]
layout(std430, binding = 5) writeonly buffer Co { float C[]; };      // [B,V,3]
void main() {
  const uint b = gl_WorkGroupID.y, v = gl_GlobalInvocationID.x;
  if (v >= p.V) return;
  const uint VV = 3u * p.V, o = (b * p.V + v) * 3u;
  vec3 T = vec3(tmean[3u * v], tmean[3u * v + 1u], tmean[3u * v + 2u]);
  for (uint j = 0u; j < p.A; ++j) {
    const uint q = j * VV + 3u * v;
    T += delta[b * p.A + j] * vec3(tbasis[q], tbasis[q + 1u], tbasis[q + 2u]);
  }
  float H[9];
  sh_basis(vec3(nrm[o], nrm[o + 1u], nrm[o + 2u]), H);
  for (uint ch = 0u; ch < 3u; ++ch) {
    float e = 0.0;
    for (uint k = 0u; k < 9u; ++k) e += gamma_[(b * 3u + ch) * 9u + k] * H[k];
    C[o + ch] = T[ch] * e;
  }
}
