#version 450
#extension GL_GOOGLE_include_directive : require
// L_G (Eq. 15), step 3: per (vertex, image), gather the triangle terms of step 2 through the
// vertex's CSR triangle list (fixed order), for every AU k in order:
//   gBau[b,k,v] = W_k(v) sum over triangles of the deformed-vertex gradient
//                 (W_k dL/dB_au[k](v): what the eta gradient's GEMM reads; padded vertex stride)
//   gSneu[b,v]  = sum_k (deformed + source gradients)                  (S_neu is in both)
// Deterministic, no atomics.
#include "deformation.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Off { uint off[]; };      // [V+1]
layout(std430, binding = 1) readonly buffer VT { uint vtx_tri[]; };   // [3T] = 3 t + corner
layout(std430, binding = 2) readonly buffer Gr { vec4 grad[]; };      // [B*K*T*6]
layout(std430, binding = 3) writeonly buffer GB { float gBau[]; };    // [B,K,Vp,3]
layout(std430, binding = 4) writeonly buffer GS { float gSneu[]; };   // [B,V,3]
layout(std430, binding = 5) readonly buffer Mask { float mask[]; };   // [K,Vp]
void main() {
  const uint b = gl_WorkGroupID.y, v = gl_GlobalInvocationID.x;
  if (v >= p.V) return;
  vec3 gs = vec3(0.0);
  for (uint k = 0u; k < p.K; ++k) {
    vec3 gd = vec3(0.0), gsrc = vec3(0.0);
    for (uint e = off[v]; e < off[v + 1u]; ++e) {
      const uint t = vtx_tri[e] / 3u, corner = vtx_tri[e] % 3u;
      const uint idx = ((b * p.K + k) * p.T + t) * 6u;
      gd += grad[idx + corner].xyz;
      gsrc += grad[idx + 3u + corner].xyz;
    }
    const uint Vp = padded_vertices(p.V), q = ((b * p.K + k) * Vp + v) * 3u;
    const float w = mask[k * Vp + v];
    gBau[q] = w * gd.x;
    gBau[q + 1u] = w * gd.y;
    gBau[q + 2u] = w * gd.z;
    gs += gd + gsrc;
  }
  const uint o = (b * p.V + v) * 3u;
  gSneu[o] = gs.x;
  gSneu[o + 1u] = gs.y;
  gSneu[o + 2u] = gs.z;
}
