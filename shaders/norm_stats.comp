#version 450
#extension GL_GOOGLE_include_directive : require
// Batch/group-norm statistics, one workgroup per unit (norm_params.glsl): mean and
// 1/sqrt(var + eps) with the biased variance, two passes (sum, then squared deviations).
// Training-mode batch norm also updates the running statistics like PyTorch:
//   rm = (1 - momentum) rm + momentum mean;  rv = (1 - momentum) rv + momentum var n/(n-1).
// Fixed-order sums: deterministic.
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 1) writeonly buffer Mean { float mean[]; };
layout(std430, binding = 2) writeonly buffer Invstd { float invstd[]; };
layout(std430, binding = 3) buffer RM { float running_mean[]; };
layout(std430, binding = 4) buffer RV { float running_var[]; };
#include "norm_params.glsl"
void main() {
  const uint u = gl_WorkGroupID.x, t = gl_LocalInvocationID.x;
  const uint base = unit_base(u);
  float s = 0.0;
  for (uint o = 0u; o < p.outer; ++o)
    for (uint i = t; i < p.inner; i += 256u) s += x[base + o * p.stride_outer + i];
  const float n = unit_count();
  const float m = group_sum(s) / n;
  float q = 0.0;
  for (uint o = 0u; o < p.outer; ++o)
    for (uint i = t; i < p.inner; i += 256u) {
      const float d = x[base + o * p.stride_outer + i] - m;
      q += d * d;
    }
  const float var = group_sum(q) / n;
  if (t == 0u) {
    mean[u] = m;
    invstd[u] = inversesqrt(var + p.eps);
    if (p.update_running != 0u) {
      running_mean[u] = (1.0 - p.momentum) * running_mean[u] + p.momentum * m;
      running_var[u] = (1.0 - p.momentum) * running_var[u] + p.momentum * var * n / max(n - 1.0, 1.0);
    }
  }
}
