#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of assemble.comp, step 2 of 2 (derivation in assemble_bwd_partial.comp):
// one invocation per (image, AU):
//   geta[b,k,m] = alpha[b,k] G[b,k,m];  galpha[b,k] = sum_m eta[b,k,m] G[b,k,m] (m in order).
#include "assemble.glsl"
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Eta { float eta[]; };       // [B,K,M]
layout(std430, binding = 1) readonly buffer Alpha { float alpha[]; };   // [B,K]
layout(std430, binding = 2) readonly buffer GG { float G[]; };          // [B,K,M]
layout(std430, binding = 3) writeonly buffer GEta { float geta[]; };    // [B,K,M]
layout(std430, binding = 4) writeonly buffer GAlpha { float galpha[]; };  // [B,K]
void main() {
  const uint i = gl_GlobalInvocationID.x;  // b * K + k
  if (i >= p.B * p.K) return;
  const float a = alpha[i];
  float ga = 0.0;
  for (uint m = 0u; m < p.M; ++m) {
    const float g = G[i * p.M + m];
    geta[i * p.M + m] = a * g;
    ga += eta[i * p.M + m] * g;
  }
  galpha[i] = ga;
}
