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
#include "albedo.glsl"
layout(local_size_x = 64) in;
layout(std430, binding = 3) readonly buffer Gm { float gamma_[]; };  // [B,3,9]
layout(std430, binding = 4) readonly buffer Nr { float nrm[]; };     // [B,V,3]
layout(std430, binding = 5) readonly buffer GC { float gC[]; };      // [B,V,3]
layout(std430, binding = 6) writeonly buffer GT { float gT[]; };     // [B,Vp,3]
layout(std430, binding = 7) writeonly buffer Qo { float q[]; };      // [B,V,3]
layout(std430, binding = 8) writeonly buffer GN { float gN[]; };     // [B,V,3]
void main() {
  const uint b = gl_WorkGroupID.y, blk = gl_GlobalInvocationID.x, v0 = 4u * blk;
  if (v0 >= p.V) return;
  const uint nv = min(4u, p.V - v0), Vp = padded_vertices(p.V);
  vec4 t0, t1, t2;
  albedo_block(b, blk, t0, t1, t2);
  float g[27];
  for (uint k = 0u; k < 27u; ++k) g[k] = gamma_[b * 27u + k];
  // The vertex loop has a runtime trip count on purpose: its body (SH basis and gradient for
  // 3 channels) is compiled once instead of unrolled 4 times (a third of the compile time).
  for (uint r = 0u; r < nv; ++r) {
    const uint o = (b * p.V + v0 + r) * 3u, ot = b * 3u * Vp + 3u * (v0 + r);
    const vec3 n = vec3(nrm[o], nrm[o + 1u], nrm[o + 2u]), T = vertex_of(t0, t1, t2, r);
    float H[9];
    sh_basis(n, H);
    vec3 gn = vec3(0.0);
    for (uint ch = 0u; ch < 3u; ++ch) {
      float gc9[9];
      float e = 0.0;
      for (uint k = 0u; k < 9u; ++k) {
        gc9[k] = g[9u * ch + k];
        e += gc9[k] * H[k];
      }
      const float gc = gC[o + ch];
      gT[ot + ch] = gc * e;
      q[o + ch] = gc * T[ch];
      gn += (gc * T[ch]) * sh_grad(n, gc9);
    }
    gN[o] = gn.x;
    gN[o + 1u] = gn.y;
    gN[o + 2u] = gn.z;
  }
  for (uint r = nv; r < 4u; ++r)  // the padding vertices of the last block
    for (uint ch = 0u; ch < 3u; ++ch) gT[b * 3u * Vp + 3u * (v0 + r) + ch] = 0.0;
}
