#version 450
#extension GL_GOOGLE_include_directive : require
// Batch-norm running statistics from a training step's saved batch statistics, applied
// only when the step's gradient was finite (state.ok of optim_params.glsl), so a step the
// optimiser skips leaves no NaN in the running statistics either:
//   rm = (1 - momentum) rm + momentum mean;  rv = (1 - momentum) rv + momentum var n / (n - 1)
// with var = 1 / invstd^2 - eps.
#include "optim_params.glsl"
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Mean { float mean[]; };
layout(std430, binding = 1) readonly buffer Invstd { float invstd[]; };
layout(std430, binding = 2) buffer RM { float running_mean[]; };
layout(std430, binding = 3) buffer RV { float running_var[]; };
layout(std430, binding = 4) readonly buffer State { OptimState st; };
layout(push_constant) uniform P { uint C; float count, momentum, eps; } p;
void main() {
  const uint c = gl_GlobalInvocationID.x;
  if (c >= p.C || st.ok == 0u) return;
  const float is = invstd[c];
  const float var = max(1.0 / (is * is) - p.eps, 0.0);
  running_mean[c] = (1.0 - p.momentum) * running_mean[c] + p.momentum * mean[c];
  running_var[c] = (1.0 - p.momentum) * running_var[c] + p.momentum * var * p.count / max(p.count - 1.0, 1.0);
}
