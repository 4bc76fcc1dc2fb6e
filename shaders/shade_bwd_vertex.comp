#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of shade.comp, pass 1 of 3 (2: shade_bwd_partial.comp, 3: sum_rows over its chunks). Derivation, with gC = dL/dC and
// E[b,v,ch] = sum_k gamma[b,ch,k] H_k(n):
//   dL/dT[b,v,ch]       = gC E                          -> gT (scratch, for delta)
//   dL/dgamma[b,ch,k]   = sum_v gC T H_k(n)             (pass 2 reduces q = gC T with H)
//   dL/ddelta[b,j]      = sum_{v,ch} gT B_tex[j,v,ch]   (pass 2)
//   dL/dn[b,v]          = sum_ch gC T dE/dn             (this pass, written to gN)
// One invocation per (vertex, image). Outputs gT, q [B,V,3] and gN [B,V,3] (overwritten).
#include "sh.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Tm { float tmean[]; };   // [V,3]
layout(std430, binding = 1) readonly buffer Tb { float tbasis[]; };  // [A,V,3]
layout(std430, binding = 2) readonly buffer Dl { float delta[]; };   // [B,A]
layout(std430, binding = 3) readonly buffer Gm { float gamma_[]; };  // [B,3,9]
layout(std430, binding = 4) readonly buffer Nr { float nrm[]; };     // [B,V,3]
layout(std430, binding = 5) readonly buffer GC { float gC[]; };      // [B,V,3]
layout(std430, binding = 6) writeonly buffer GT { float gT[]; };     // [B,V,3]
layout(std430, binding = 7) writeonly buffer Q { float q[]; };       // [B,V,3]
layout(std430, binding = 8) writeonly buffer GN { float gN[]; };     // [B,V,3]
void main() {
  const uint b = gl_WorkGroupID.y, v = gl_GlobalInvocationID.x;
  if (v >= p.V) return;
  const uint VV = 3u * p.V, o = (b * p.V + v) * 3u;
  vec3 T = vec3(tmean[3u * v], tmean[3u * v + 1u], tmean[3u * v + 2u]);
  for (uint j = 0u; j < p.A; ++j) {
    const uint s = j * VV + 3u * v;
    T += delta[b * p.A + j] * vec3(tbasis[s], tbasis[s + 1u], tbasis[s + 2u]);
  }
  const vec3 n = vec3(nrm[o], nrm[o + 1u], nrm[o + 2u]);
  float H[9];
  sh_basis(n, H);
  vec3 gn = vec3(0.0);
  for (uint ch = 0u; ch < 3u; ++ch) {
    float g[9];
    float e = 0.0;
    for (uint k = 0u; k < 9u; ++k) {
      g[k] = gamma_[(b * 3u + ch) * 9u + k];
      e += g[k] * H[k];
    }
    const float gc = gC[o + ch];
    gT[o + ch] = gc * e;
    q[o + ch] = gc * T[ch];
    gn += (gc * T[ch]) * sh_grad(n, g);
  }
  gN[o] = gn.x;
  gN[o + 1u] = gn.y;
  gN[o + 2u] = gn.z;
}
