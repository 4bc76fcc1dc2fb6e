#version 450
#extension GL_GOOGLE_include_directive : require
// AU-relationship loss, paper Eq. 10. For each pair (i, j) of C2 with prior conditionals
//   a = p(z_i=1 | z_j=1), b = p(z_i=1 | z_j=0), c = p(z_j=1 | z_i=1), d = p(z_j=1 | z_i=0):
//   q_i = p_j a + (1 - p_j) b,  q_j = p_i c + (1 - p_i) d  (Bernoulli expectations)
//   L = lambda / (B |C2|) sum_b sum_pairs KL(p_i || q_i) + KL(p_j || q_j)
// with p = sigmoid((alpha - tau) / eps) clamped to [1e-6, 1 - 1e-6] inside the logs.
// Gradients: dKL(p||q)/dp = log(p/q) - log((1-p)/(1-q)), dKL/dq = (1-p)/(1-q) - p/q;
//   dL/dp_i += dKL_i/dp + dKL_j/dq_j (c - d);  dL/dp_j += dKL_j/dp + dKL_i/dq_i (a - b);
//   dL/dalpha = dL/dp p (1 - p) / eps, ADDED into galpha.
// One workgroup; invocation t handles images t, t + 256, ..., pairs in order: deterministic.
#include "kernel_limits.h"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Al { float alpha[]; };   // [B,K]
layout(std430, binding = 1) readonly buffer Pr { uint pairs[]; };    // [P,2] AU indices into K
layout(std430, binding = 2) readonly buffer Cd { vec4 cond[]; };     // [P] (a, b, c, d)
layout(std430, binding = 3) buffer GA { float galpha[]; };           // [B,K]
layout(std430, binding = 4) writeonly buffer Ls { float loss[]; };   // [1]
layout(push_constant) uniform P_ { uint B; uint K; uint P; float tau; float eps; float lambda; } p;
shared float part[256];
float prob(float a) { return 1.0 / (1.0 + exp(-(a - p.tau) / p.eps)); }
float kl(float x, float q) { return x * log(x / q) + (1.0 - x) * log((1.0 - x) / (1.0 - q)); }
void main() {
  const uint t = gl_LocalInvocationID.x;
  const float norm = p.lambda / (float(p.B) * float(max(p.P, 1u)));
  float acc = 0.0;
  for (uint b = t; b < p.B; b += 256u) {
    float gp[AUFACE_MAX_AUS];
    for (uint k = 0u; k < AUFACE_MAX_AUS; ++k) gp[k] = 0.0;
    for (uint e = 0u; e < p.P; ++e) {
      const uint ki = pairs[2u * e], kj = pairs[2u * e + 1u];
      const vec4 cd = cond[e];
      const float pi = clamp(prob(alpha[b * p.K + ki]), 1e-6, 1.0 - 1e-6);
      const float pj = clamp(prob(alpha[b * p.K + kj]), 1e-6, 1.0 - 1e-6);
      const float qi = pj * cd.x + (1.0 - pj) * cd.y, qj = pi * cd.z + (1.0 - pi) * cd.w;
      acc += norm * (kl(pi, qi) + kl(pj, qj));
      const float dpi = log(pi / qi) - log((1.0 - pi) / (1.0 - qi));
      const float dpj = log(pj / qj) - log((1.0 - pj) / (1.0 - qj));
      const float dqi = (1.0 - pi) / (1.0 - qi) - pi / qi, dqj = (1.0 - pj) / (1.0 - qj) - pj / qj;
      gp[ki] += dpi + dqj * (cd.z - cd.w);
      gp[kj] += dpj + dqi * (cd.x - cd.y);
    }
    for (uint k = 0u; k < p.K; ++k) {
      const float pk = prob(alpha[b * p.K + k]);
      galpha[b * p.K + k] += norm * gp[k] * pk * (1.0 - pk) / p.eps;
    }
  }
  part[t] = acc;
  barrier();
  for (uint s = 128u; s > 0u; s >>= 1u) {
    if (t < s) part[t] += part[t + s];
    barrier();
  }
  if (t == 0u) loss[0] = part[0];
}
