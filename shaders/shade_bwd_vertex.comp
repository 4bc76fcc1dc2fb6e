#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of shade.comp, pass 1 of 3 (2: shade_bwd_partial.comp, 3: sum_rows over its chunks). Derivation, with gC = dL/dC and
// E[b,v,ch] = sum_k gamma[b,ch,k] H_k(n):
//   dL/dT[b,v,ch]       = gC E                          -> gT (scratch, for delta)
//   dL/dgamma[b,ch,k]   = sum_v gC T H_k(n)             (pass 2 reduces q = gC T with H)
//   dL/ddelta[b,j]      = sum_{v,ch} gT B_tex[j,v,ch]   (pass 2)
//   dL/dn[b,v]          = sum_ch gC T dE/dn             (this pass, written to gN)
// One invocation per (block of 4 vertices, image), as shade.comp. Outputs gT in the padded
// block layout [B,Vp,3] (zeros past V, for pass 2's vec4 loads), q and gN [B,V,3] (overwritten).
#include "sh.glsl"
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Tm { float tmean[]; };   // [V,3]
layout(std430, binding = 1) readonly buffer Tb { vec4 tbasis[]; };   // [A,Vp,3]
layout(std430, binding = 2) readonly buffer Dl { float delta[]; };   // [B,A]
layout(std430, binding = 3) readonly buffer Gm { float gamma_[]; };  // [B,3,9]
layout(std430, binding = 4) readonly buffer Nr { float nrm[]; };     // [B,V,3]
layout(std430, binding = 5) readonly buffer GC { float gC[]; };      // [B,V,3]
layout(std430, binding = 6) writeonly buffer GT { vec4 gT[]; };      // [B,Vp,3]
layout(std430, binding = 7) writeonly buffer Qo { float q[]; };      // [B,V,3]
layout(std430, binding = 8) writeonly buffer GN { float gN[]; };     // [B,V,3]
void main() {
  const uint b = gl_WorkGroupID.y, blk = gl_GlobalInvocationID.x, v0 = 4u * blk;
  const uint Q = 3u * padded_vertices(p.V) / 4u;
  if (v0 >= p.V) return;
  const uint nf = 3u * min(4u, p.V - v0);
  float m12[12];
  for (uint j = 0u; j < 12u; ++j) m12[j] = j < nf ? tmean[3u * v0 + j] : 0.0;
  vec4 t0 = vec4(m12[0], m12[1], m12[2], m12[3]), t1 = vec4(m12[4], m12[5], m12[6], m12[7]),
       t2 = vec4(m12[8], m12[9], m12[10], m12[11]);
  for (uint j = 0u; j < p.A; ++j) {
    const float d = delta[b * p.A + j];
    const uint s = j * Q + 3u * blk;
    t0 += d * tbasis[s];
    t1 += d * tbasis[s + 1u];
    t2 += d * tbasis[s + 2u];
  }
  const float T[12] = float[12](t0.x, t0.y, t0.z, t0.w, t1.x, t1.y, t1.z, t1.w, t2.x, t2.y, t2.z, t2.w);
  float gt[12];
  for (uint j = 0u; j < 12u; ++j) gt[j] = 0.0;
  for (uint r = 0u; r < 4u; ++r) {  // constant bound: T[] and gt[] indices stay constants
    if (3u * r >= nf) continue;
    const uint o = (b * p.V + v0 + r) * 3u;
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
      gt[3u * r + ch] = gc * e;
      q[o + ch] = gc * T[3u * r + ch];
      gn += (gc * T[3u * r + ch]) * sh_grad(n, g);
    }
    gN[o] = gn.x;
    gN[o + 1u] = gn.y;
    gN[o + 2u] = gn.z;
  }
  gT[b * Q + 3u * blk] = vec4(gt[0], gt[1], gt[2], gt[3]);
  gT[b * Q + 3u * blk + 1u] = vec4(gt[4], gt[5], gt[6], gt[7]);
  gT[b * Q + 3u * blk + 2u] = vec4(gt[8], gt[9], gt[10], gt[11]);
}
