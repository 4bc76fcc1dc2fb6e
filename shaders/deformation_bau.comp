#version 450
#extension GL_GOOGLE_include_directive : require
// L_G (Eq. 15), step 1: the subject's neutral S_neu = mean + B_id beta and its AU blendshapes
// B_au[b,k,v] = W_k(v) sum_m eta[b,k,m] B_exp[m](v) (Eq. 3, 5) per vertex. The m loop is
// outside the k loop (8 AUs at a time), so each expression shape is read once per 8 AUs.
// One invocation per (vertex, image). Outputs S_neu [B,V,3], B_au [B,K,V,3].
#include "deformation.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Mean { float mean_[]; };  // [V,3]
layout(std430, binding = 1) readonly buffer Bid { float bid[]; };     // [N,Vp,3]
layout(std430, binding = 2) readonly buffer Bexp { float bexp[]; };   // [M,Vp,3]
layout(std430, binding = 3) readonly buffer Mask { float mask[]; };   // [K,Vp]
layout(std430, binding = 4) readonly buffer Beta { float beta[]; };   // [B,N]
layout(std430, binding = 7) readonly buffer Eta { float eta[]; };     // [B,K,M]
layout(std430, binding = 5) writeonly buffer Sn { float Sneu[]; };    // [B,V,3]
layout(std430, binding = 6) writeonly buffer Ba { float Bau[]; };     // [B,K,V,3]
void main() {
  const uint b = gl_WorkGroupID.y, v = gl_GlobalInvocationID.x;
  if (v >= p.V) return;
  const uint VV = 3u * p.V, Vp = padded_vertices(p.V), VB = 3u * Vp;  // VB: the bases' mode stride
  vec3 s = vec3(mean_[3u * v], mean_[3u * v + 1u], mean_[3u * v + 2u]);
  for (uint n = 0u; n < p.N; ++n) s += beta[b * p.N + n] * vec3(bid[n * VB + 3u * v], bid[n * VB + 3u * v + 1u], bid[n * VB + 3u * v + 2u]);
  const uint o = b * VV + 3u * v;
  Sneu[o] = s.x;
  Sneu[o + 1u] = s.y;
  Sneu[o + 2u] = s.z;
  for (uint k0 = 0u; k0 < p.K; k0 += 8u) {
    const uint nk = min(8u, p.K - k0);
    vec3 acc[8];
    for (uint j = 0u; j < 8u; ++j) acc[j] = vec3(0.0);
    for (uint m = 0u; m < p.M; ++m) {
      const vec3 e = vec3(bexp[m * VB + 3u * v], bexp[m * VB + 3u * v + 1u], bexp[m * VB + 3u * v + 2u]);
      for (uint j = 0u; j < nk; ++j) acc[j] += eta[(b * p.K + k0 + j) * p.M + m] * e;
    }
    for (uint j = 0u; j < nk; ++j) {
      const uint k = k0 + j, q = ((b * p.K + k) * p.V + v) * 3u;
      const vec3 d = mask[k * Vp + v] * acc[j];
      Bau[q] = d.x;
      Bau[q + 1u] = d.y;
      Bau[q + 2u] = d.z;
    }
  }
}
