#version 450
#extension GL_GOOGLE_include_directive : require
// Deterministic sum, vec4 variant (element count a multiple of 4, 16-byte aligned; the host
// picks it, ops/blas.cpp). Workgroup g adds vec4s x[g*chunk4, min(n4, (g+1)*chunk4)):
//   invocation t keeps two vec4 sums; vec4 begin + (2*it + j)*256 + t goes to sum j;
//   a = a0 + a1 (per lane); s = (a.x + a.y) + (a.z + a.w);
//   then the same shared-memory tree as reduce_sum.comp. Fixed order: bit-identical results.
#include "common.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer X { vec4 x[]; };
layout(std430, binding = 1) writeonly buffer O { float out_[]; };
layout(push_constant) uniform P { uint n4; uint chunk4; uint groups; } p;
shared float s[256];
void main() {
  const uint g = flat_group_id();
  if (g >= p.groups) return;
  const uint t = gl_LocalInvocationID.x;
  const uint begin = g * p.chunk4;
  const uint end = min(p.n4, begin + p.chunk4);
  vec4 a0 = vec4(0.0), a1 = vec4(0.0);
  const uint steps = p.chunk4 / 512u;  // uniform trip count: lavapipe keeps the loop vectorised
  for (uint k = 0u; k < steps; ++k) {
    const uint i = begin + k * 512u + t;
    if (i < end) a0 += x[i];
    if (i + 256u < end) a1 += x[i + 256u];
  }
  const vec4 a = a0 + a1;
  s[t] = (a.x + a.y) + (a.z + a.w);
  barrier();
  for (uint w = 128u; w > 0u; w >>= 1u) {
    if (t < w) s[t] += s[t + w];
    barrier();
  }
  if (t == 0u) out_[g] = s[0];
}
