#version 450
#extension GL_GOOGLE_include_directive : require
// Arithmetic ceiling: 8 independent vec4 multiply-add chains per invocation, `iters` steps.
// Flops = invocations * iters * 8 chains * 4 lanes * 2. out[i] keeps the chains alive.
#include "common.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) writeonly buffer O { float out_[]; };
layout(push_constant) uniform P { uint iters; uint n; } p;
void main() {
  const uint i = flat_group_id() * 256u + gl_LocalInvocationID.x;
  if (i >= p.n) return;
  const float f = float(i) * 1e-7;
  vec4 m = vec4(0.999, 0.998, 0.997, 0.996), c = vec4(1e-4);
  vec4 v0 = vec4(f), v1 = v0 + 0.1, v2 = v0 + 0.2, v3 = v0 + 0.3, v4 = v0 + 0.4, v5 = v0 + 0.5, v6 = v0 + 0.6, v7 = v0 + 0.7;
  for (uint k = 0u; k < p.iters; ++k) {
    v0 = v0 * m + c; v1 = v1 * m + c; v2 = v2 * m + c; v3 = v3 * m + c;
    v4 = v4 * m + c; v5 = v5 * m + c; v6 = v6 * m + c; v7 = v7 * m + c;
  }
  const vec4 s = ((v0 + v1) + (v2 + v3)) + ((v4 + v5) + (v6 + v7));
  out_[i] = s.x + s.y + s.z + s.w;
}
