#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of norm_apply, pass 1: per unit u, with xhat = (x - mean) invstd and
// g = dy (masked by y > 0 when the forward applied relu), sums[u] = (sum g gamma, sum g gamma xhat).
// Also per channel (dispatch y = 1): dgamma[c] = sum_{n,p} g xhat, dbeta[c] = sum_{n,p} g.
// Dispatch x = max(units, C), y = 2 (row 0: units, row 1: channels). Fixed order.
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 1) readonly buffer DY { float dy[]; };
layout(std430, binding = 2) readonly buffer Mean { float mean[]; };
layout(std430, binding = 3) readonly buffer Invstd { float invstd[]; };
layout(std430, binding = 4) readonly buffer Gamma { float gamma[]; };
layout(std430, binding = 5) readonly buffer Beta { float beta[]; };
layout(std430, binding = 6) writeonly buffer Sums { float sums[]; };
layout(std430, binding = 7) writeonly buffer DGamma { float dgamma[]; };
layout(std430, binding = 8) writeonly buffer DBeta { float dbeta[]; };
#include "norm_params.glsl"

// The masked upstream gradient at element idx of channel c in unit u.
// The relu test repeats norm_apply's arithmetic so the mask is exactly the forward's.
float upstream(uint idx, uint c, uint u, out float xhat) {
  const float xv = x[idx];
  xhat = (xv - mean[u]) * invstd[u];
  float g = dy[idx];
  if (p.relu != 0u) {
    const float a = gamma[c] * invstd[u], b = beta[c] - a * mean[u];
    if (a * xv + b <= 0.0) g = 0.0;
  }
  return g;
}

void main() {
  const uint t = gl_LocalInvocationID.x;
  if (gl_WorkGroupID.y == 0u) {
    const uint u = gl_WorkGroupID.x;
    if (u >= p.units) return;  // uniform per workgroup
    const uint base = unit_base(u);
    float s1 = 0.0, s2 = 0.0;
    for (uint o = 0u; o < p.outer; ++o)
      for (uint i = t; i < p.inner; i += 256u) {
        const uint idx = base + o * p.stride_outer + i;
        const uint c = p.G == 0u ? u : (u % p.G) * (p.C / p.G) + i / p.HW;
        float xh;
        const float g = upstream(idx, c, u, xh) * gamma[c];
        s1 += g;
        s2 += g * xh;
      }
    s1 = group_sum(s1);
    s2 = group_sum(s2);
    if (t == 0u) {
      sums[2u * u] = s1;
      sums[2u * u + 1u] = s2;
    }
  } else {
    const uint c = gl_WorkGroupID.x;
    if (c >= p.C) return;
    float s1 = 0.0, s2 = 0.0;
    for (uint n = 0u; n < p.N; ++n) {
      const uint u = unit_of(n, c), plane = (n * p.C + c) * p.HW;
      for (uint i = t; i < p.HW; i += 256u) {
        float xh;
        const float g = upstream(plane + i, c, u, xh);
        s1 += g;
        s2 += g * xh;
      }
    }
    s1 = group_sum(s1);
    s2 = group_sum(s2);
    if (t == 0u) {
      dgamma[c] = s2;
      dbeta[c] = s1;
    }
  }
}
