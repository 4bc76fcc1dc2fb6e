#version 450
#extension GL_GOOGLE_include_directive : require
// AU-label loss, paper Eq. 7-8: p_k = sigmoid((alpha_k - tau) / eps), binary cross-entropy over
// the annotated AUs only (labels 0 or 1; any other value, e.g. BP4D's 9, is "not coded" and
// skipped), averaged over all annotated entries of the batch, times lambda. Stable form with
// x = (alpha - tau) / eps: bce = max(x, 0) - x z + log(1 + exp(-|x|)), d bce / d alpha =
// (sigmoid(x) - z) / eps. Gradient ADDED into galpha. One workgroup: invocation t handles
// images t, t + 256, ...; counts and sums by fixed shared-memory trees: deterministic.
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Al { float alpha[]; };   // [B,K]
layout(std430, binding = 1) readonly buffer Lb { float labels[]; };  // [B,K]
layout(std430, binding = 2) buffer GA { float galpha[]; };           // [B,K]
layout(std430, binding = 3) writeonly buffer Ls { float loss[]; };   // [1]
layout(push_constant) uniform P { uint B; uint K; float tau; float eps; float lambda; } p;
shared float part[256];
bool coded(float z) { return z == 0.0 || z == 1.0; }
float tree(float v) {
  const uint t = gl_LocalInvocationID.x;
  part[t] = v;
  barrier();
  for (uint s = 128u; s > 0u; s >>= 1u) {
    if (t < s) part[t] += part[t + s];
    barrier();
  }
  const float r = part[0];
  barrier();
  return r;
}
void main() {
  const uint t = gl_LocalInvocationID.x;
  float n = 0.0;
  for (uint b = t; b < p.B; b += 256u)
    for (uint k = 0u; k < p.K; ++k) n += coded(labels[b * p.K + k]) ? 1.0 : 0.0;
  const float count = tree(n);
  const float norm = p.lambda / max(count, 1.0);
  float acc = 0.0;
  for (uint b = t; b < p.B; b += 256u)
    for (uint k = 0u; k < p.K; ++k) {
      const uint i = b * p.K + k;
      const float z = labels[i];
      if (!coded(z)) continue;
      const float x = (alpha[i] - p.tau) / p.eps;
      acc += norm * (max(x, 0.0) - x * z + log(1.0 + exp(-abs(x))));
      galpha[i] += norm * (1.0 / (1.0 + exp(-x)) - z) / p.eps;
    }
  const float total = tree(acc);
  if (t == 0u) loss[0] = total;
}
