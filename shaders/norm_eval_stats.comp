#version 450
#extension GL_GOOGLE_include_directive : require
// Evaluation-mode batch norm: the statistics are the running ones.
layout(local_size_x = 64) in;
layout(std430, binding = 0) writeonly buffer Mean { float mean[]; };
layout(std430, binding = 1) writeonly buffer Invstd { float invstd[]; };
layout(std430, binding = 2) readonly buffer RM { float running_mean[]; };
layout(std430, binding = 3) readonly buffer RV { float running_var[]; };
#include "norm_params.glsl"
void main() {
  const uint c = gl_GlobalInvocationID.x;
  if (c >= p.C) return;
  mean[c] = running_mean[c];
  invstd[c] = inversesqrt(running_var[c] + p.eps);
}
