#version 450
#extension GL_GOOGLE_include_directive : require
// y = gamma[c] (x - mean[u]) invstd[u] + beta[c], then max(y, 0) when relu is set.
// Dispatch: x = ceil(HW / 1024) (4 elements per invocation), y = C, z = N.
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 1) readonly buffer Mean { float mean[]; };
layout(std430, binding = 2) readonly buffer Invstd { float invstd[]; };
layout(std430, binding = 3) readonly buffer Gamma { float gamma[]; };
layout(std430, binding = 4) readonly buffer Beta { float beta[]; };
layout(std430, binding = 5) writeonly buffer Y { float y[]; };
#include "norm_params.glsl"
void main() {
  const uint c = gl_WorkGroupID.y, n = gl_WorkGroupID.z;
  const uint u = unit_of(n, c);
  const float a = gamma[c] * invstd[u], b = beta[c] - a * mean[u];
  const uint plane = (n * p.C + c) * p.HW;
  for (uint l = 0u; l < 4u; ++l) {
    const uint i = gl_WorkGroupID.x * 1024u + l * 256u + gl_LocalInvocationID.x;
    if (i >= p.HW) break;
    float v = a * x[plane + i] + b;
    if (p.relu != 0u && v < 0.0) v = 0.0;  // keeps NaN (max(NaN, 0) may return 0)
    y[plane + i] = v;
  }
}
