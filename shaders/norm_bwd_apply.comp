#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of norm_apply, pass 2 (overwrites dx), with g = masked dy gamma[c]:
//   training: dx = invstd (g - sum g / n - xhat sum(g xhat) / n)   (statistics depend on x)
//   eval:     dx = invstd g                                        (running statistics)
// Dispatch: x = ceil(HW / 1024), y = C, z = N.
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 1) readonly buffer DY { float dy[]; };
layout(std430, binding = 2) readonly buffer Mean { float mean[]; };
layout(std430, binding = 3) readonly buffer Invstd { float invstd[]; };
layout(std430, binding = 4) readonly buffer Gamma { float gamma[]; };
layout(std430, binding = 5) readonly buffer Beta { float beta[]; };
layout(std430, binding = 6) readonly buffer Sums { float sums[]; };
layout(std430, binding = 7) writeonly buffer DX { float dx[]; };
#include "norm_params.glsl"
void main() {
  const uint c = gl_WorkGroupID.y, n = gl_WorkGroupID.z;
  const uint u = unit_of(n, c);
  const float m = mean[u], is = invstd[u], ga = gamma[c], be = beta[c];
  const float cnt = unit_count();
  const float k1 = p.training != 0u ? sums[2u * u] / cnt : 0.0;
  const float k2 = p.training != 0u ? sums[2u * u + 1u] / cnt : 0.0;
  const float a = ga * is, b = be - a * m;  // norm_apply's affine, for the relu mask
  const uint plane = (n * p.C + c) * p.HW;
  for (uint l = 0u; l < 4u; ++l) {
    const uint i = gl_WorkGroupID.x * 1024u + l * 256u + gl_LocalInvocationID.x;
    if (i >= p.HW) break;
    const float xv = x[plane + i];
    const float xh = (xv - m) * is;
    float g = dy[plane + i];
    if (p.relu != 0u && a * xv + b <= 0.0) g = 0.0;
    dx[plane + i] = is * (g * ga - k1 - xh * k2);
  }
}
