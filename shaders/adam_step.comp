#version 450
#extension GL_GOOGLE_include_directive : require
// Adam / AdamW step over one parameter tensor (Kingma and Ba; decoupled weight decay of
// Loshchilov and Hutter). Per element i, with step t (bias corrections from the host):
//   m = b1 m + (1 - b1) g;  v = b2 v + (1 - b2) g^2
//   p -= lr_i (m / c1 / (sqrt(v / c2) + eps) + wd p),   c1 = 1 - b1^t, c2 = 1 - b2^t
// lr_i = lr * pattern[i % period]: one learning rate per parameter group laid out with a
// period (e.g. pose = pitch, yaw, roll, s, tx, ty per image). The result is clamped to
// [lower, upper] (projected Adam; +-FLT_MAX = unbounded). Elementwise: deterministic.
#include "common.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) buffer Param { float param[]; };
layout(std430, binding = 1) readonly buffer Grad { float grad[]; };
layout(std430, binding = 2) buffer M1 { float m1[]; };
layout(std430, binding = 3) buffer M2 { float m2[]; };
layout(push_constant) uniform P {
  uint n, period;
  float lr, beta1, beta2, eps, c1, c2, wd, lower, upper;
  float pattern[8];
} p;
void main() {
  const uint i = flat_group_id() * 256u + gl_LocalInvocationID.x;
  if (i >= p.n) return;
  const float g = grad[i];
  const float m = p.beta1 * m1[i] + (1.0 - p.beta1) * g;
  const float v = p.beta2 * m2[i] + (1.0 - p.beta2) * g * g;
  m1[i] = m;
  m2[i] = v;
  const float lr = p.lr * p.pattern[i % p.period];
  param[i] = clamp(param[i] - lr * ((m / p.c1) / (sqrt(v / p.c2) + p.eps) + p.wd * param[i]), p.lower, p.upper);
}
