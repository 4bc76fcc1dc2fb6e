#version 450
#extension GL_GOOGLE_include_directive : require
// Shape assembly, paper Eq. 3, 5, 6, for a batch of images b:
//   S[b,v] = mean[v] + sum_n beta[b,n] B_id[n,v] + sum_k alpha[b,k] B_au[b,k][v]
//   B_au[b,k][v] = sum_m eta[b,k,m] W[k,v] B_exp[m,v]
// W[k,v] is a scalar per vertex, so the AU part factors per vertex as
//   sum_m c[b,m,v] B_exp[m,v],  c[b,m,v] = sum_k (alpha[b,k] eta[b,k,m]) W[k,v],
// and B_au is never materialised. One invocation per (vertex, image): x = vertex, y = image.
// a[k,m] = alpha[b,k] eta[b,k,m] is staged in shared memory (K*M <= 2048), laid out [m][k];
// the vertex's K mask values are loaded once into registers. K is a specialisation constant
// (constant_id 0, = the push constant K) so the k loops unroll and w[] stays in registers:
// reloading the masks for every m made this kernel 80x slower than its floor on lavapipe,
// a dynamic K still 45x.
// Bases are mode-major [mode][vertex][xyz] (model/face_model.h).
#include "assemble.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Mean { float mean_[]; };   // [V,3]
layout(std430, binding = 1) readonly buffer Bid { float bid[]; };      // [N,V,3]
layout(std430, binding = 2) readonly buffer Bexp { float bexp[]; };    // [M,V,3]
layout(std430, binding = 3) readonly buffer Mask { float mask[]; };    // [K,V]
layout(std430, binding = 4) readonly buffer Beta { float beta[]; };    // [B,N]
layout(std430, binding = 5) readonly buffer Eta { float eta[]; };      // [B,K,M]
layout(std430, binding = 6) readonly buffer Alpha { float alpha[]; };  // [B,K]
layout(std430, binding = 7) writeonly buffer Shape { float S[]; };     // [B,V,3]

layout(constant_id = 0) const uint KS = 1u;
shared float a_mk[2048];

void main() {
  const uint b = gl_WorkGroupID.y;
  const uint v = gl_GlobalInvocationID.x;
  const uint KM = p.K * p.M;
  for (uint i = gl_LocalInvocationID.x; i < KM; i += 256u) {
    const uint k = i / p.M, m = i % p.M;
    a_mk[m * KS + k] = alpha[b * p.K + k] * eta[b * KM + i];
  }
  barrier();
  if (v >= p.V) return;
  const uint VV = p.V * 3u;
  vec3 s = vec3(mean_[3u * v], mean_[3u * v + 1u], mean_[3u * v + 2u]);
  for (uint n = 0u; n < p.N; ++n) {
    const uint o = n * VV + 3u * v;
    s += beta[b * p.N + n] * vec3(bid[o], bid[o + 1u], bid[o + 2u]);
  }
  float w[KS];
  for (uint k = 0u; k < KS; ++k) w[k] = mask[k * p.V + v];
  for (uint m = 0u; m < p.M; ++m) {
    float c = 0.0;
    for (uint k = 0u; k < KS; ++k) c += a_mk[m * KS + k] * w[k];
    const uint o = m * VV + 3u * v;
    s += c * vec3(bexp[o], bexp[o + 1u], bexp[o + 2u]);
  }
  const uint out_o = b * VV + 3u * v;
  S[out_o] = s.x;
  S[out_o + 1u] = s.y;
  S[out_o + 2u] = s.z;
}
