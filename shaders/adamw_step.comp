#version 450
#extension GL_GOOGLE_include_directive : require
// AdamW over one flat parameter buffer (Loshchilov and Hutter), gated by optim_gate:
//   g = scale grad;  m = b1 m + (1 - b1) g;  v = b2 v + (1 - b2) g^2
//   p -= lr (m / c1 / (sqrt(v / c2) + eps) + wd p)     (wd only for i < decay_end)
// Nothing is written when the gate says the gradient was not finite. With rules (engine/nn/
// optim.h ElementRule) element i steps with lr * rule.x, is left alone (moments too) when
// rule.x = 0, and is clamped to [rule.y, rule.z] after the step (projected Adam).
#include "common.glsl"
#include "optim_params.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) buffer Param { float param[]; };
layout(std430, binding = 1) readonly buffer Grad { float grad[]; };
layout(std430, binding = 2) buffer M1 { float m1[]; };
layout(std430, binding = 3) buffer M2 { float m2[]; };
layout(std430, binding = 4) readonly buffer State { OptimState st; };
layout(std430, binding = 5) readonly buffer Rules { vec4 rule[]; };  // (lr scale, lower, upper, -)
layout(push_constant) uniform P { uint n, decay_end; float beta1, beta2, eps, wd; uint rules; } p;
void main() {
  const uint i = flat_group_id() * 256u + gl_LocalInvocationID.x;
  if (i >= p.n || st.ok == 0u) return;
  const vec4 r = p.rules != 0u ? rule[i] : vec4(1.0, -3.402823466e38, 3.402823466e38, 0.0);
  if (r.x == 0.0) return;
  const float g = grad[i] * st.scale;
  const float m = p.beta1 * m1[i] + (1.0 - p.beta1) * g;
  const float v = p.beta2 * m2[i] + (1.0 - p.beta2) * g * g;
  m1[i] = m;
  m2[i] = v;
  const float wd = i < p.decay_end ? p.wd : 0.0;
  const float x = param[i] - st.lr * r.x * ((m / st.c1) / (sqrt(v / st.c2) + p.eps) + wd * param[i]);
  param[i] = p.rules != 0u ? clamp(x, r.y, r.z) : x;
}
