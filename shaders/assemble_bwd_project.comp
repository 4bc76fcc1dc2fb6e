#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of assemble.comp, step 1 of 3. With gS = dL/dS [B,V,3]:
//   e[b,m,v] = B_exp[m,v] . gS[b,v]      (the expression part, per vertex)
// Derivation of the whole backward (assemble.comp's forward):
//   dL/dbeta[b,n]    = sum_v B_id[n,v] . gS[b,v]                    (step 2)
//   G[b,k,m]         = sum_v W[k,v] e[b,m,v]                        (step 2)
//   dL/deta[b,k,m]   = alpha[b,k] G[b,k,m]                          (step 3)
//   dL/dalpha[b,k]   = sum_m eta[b,k,m] G[b,k,m]                    (step 3)
// since S[b,v] depends on eta[b,k,m] through alpha[b,k] W[k,v] B_exp[m,v].
// One invocation per (vertex, image).
#include "assemble.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Bexp { float bexp[]; };  // [M,V,3]
layout(std430, binding = 1) readonly buffer GS { float gS[]; };      // [B,V,3]
layout(std430, binding = 2) writeonly buffer E { float e[]; };       // [B,M,V]
void main() {
  const uint b = gl_WorkGroupID.y;
  const uint v = gl_GlobalInvocationID.x;
  if (v >= p.V) return;
  const uint VV = p.V * 3u;
  const uint g = b * VV + 3u * v;
  const vec3 gs = vec3(gS[g], gS[g + 1u], gS[g + 2u]);
  for (uint m = 0u; m < p.M; ++m) {
    const uint o = m * VV + 3u * v;
    e[(b * p.M + m) * p.V + v] = dot(vec3(bexp[o], bexp[o + 1u], bexp[o + 2u]), gs);
  }
}
