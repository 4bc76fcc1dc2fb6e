#version 450
#extension GL_GOOGLE_include_directive : require
// Identity-consistency loss, paper Eq. 4, over groups of F consecutive images (one subject
// each; B = G F): L = lambda / G sum_groups 1 / (2 F (F - 1)) sum_{i,j} |beta_i - beta_j|_e,
// with |d|_e = sqrt(|d|^2 + e^2), e = 1e-6, so the gradient at d = 0 is 0, not NaN:
//   dL/dbeta_i = lambda / G * 2 / (2 F (F - 1)) sum_{j != i} d_ij / |d_ij|_e  (ADDED into gbeta)
// (each unordered pair appears twice in sum_{i,j}). One workgroup; invocation t handles images
// t, t + 256, ... (each writes only its own gradient row): deterministic.
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Be { float beta[]; };   // [B,N]
layout(std430, binding = 1) buffer GB { float gbeta[]; };           // [B,N]
layout(std430, binding = 2) writeonly buffer Ls { float loss[]; };  // [1]
layout(push_constant) uniform P { uint B; uint N; uint F; float lambda; } p;
shared float part[256];
void main() {
  const uint t = gl_LocalInvocationID.x;
  const uint G = p.B / p.F;
  const float norm = p.lambda / (float(G) * 2.0 * float(p.F) * float(p.F - 1u));
  float acc = 0.0;
  for (uint i = t; i < p.B; i += 256u) {
    const uint g0 = (i / p.F) * p.F;
    for (uint j = g0; j < g0 + p.F; ++j) {
      if (j == i) continue;
      float d2 = 0.0;
      for (uint n = 0u; n < p.N; ++n) {
        const float d = beta[i * p.N + n] - beta[j * p.N + n];
        d2 += d * d;
      }
      const float len = sqrt(d2 + 1e-12);
      acc += norm * len;  // the (i, j) term; (j, i) is added by image j
      for (uint n = 0u; n < p.N; ++n) gbeta[i * p.N + n] += norm * 2.0 * (beta[i * p.N + n] - beta[j * p.N + n]) / len;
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
