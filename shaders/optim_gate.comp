#version 450
#extension GL_GOOGLE_include_directive : require
// Pass 2 of the global gradient norm and the step gate: sums the partials (fixed order),
// then decides: a non-finite norm skips the step (counted; weights and moments untouched);
// otherwise the step counter advances, the clipping factor min(1, max_norm / norm) and the
// bias corrections are written for adamw_step.
#include "optim_params.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Part { float part[]; };
layout(std430, binding = 1) buffer State { OptimState st; };
layout(push_constant) uniform P { uint groups; float max_norm, beta1, beta2; } p;
shared float red[256];
// b^n by repeated squaring: exact at n = 1 (GLSL's pow is exp2(n log2 b), whose error 1 - b^n
// amplifies a thousandfold for beta2 = 0.999), and a function of n alone, so a resumed run
// gets the bits an uninterrupted one had.
float powi(float b, uint n) {
  float r = 1.0;
  while (n > 0u) {
    if ((n & 1u) != 0u) r *= b;
    b *= b;
    n >>= 1u;
  }
  return r;
}
void main() {
  const uint tid = gl_LocalInvocationID.x;
  float s = 0.0;
  for (uint i = tid; i < p.groups; i += 256u) s += part[i];
  red[tid] = s;
  barrier();
  for (uint w = 128u; w > 0u; w >>= 1u) {
    if (tid < w) red[tid] += red[tid + w];
    barrier();
  }
  if (tid != 0u) return;
  const float norm = sqrt(red[0]);
  st.grad_norm = norm;
  if (isnan(norm) || isinf(norm)) {
    st.ok = 0u;
    st.skipped += 1u;
    st.scale = 0.0;
    return;
  }
  st.ok = 1u;
  st.step += 1u;
  float scale = 1.0;
  if (p.max_norm > 0.0 && norm > p.max_norm) {
    scale = p.max_norm / (norm + 1e-6);
    st.clipped += 1u;
  }
  st.scale = scale;
  st.c1 = 1.0 - powi(p.beta1, st.step);
  st.c2 = 1.0 - powi(p.beta2, st.step);
}
