#version 450
#extension GL_GOOGLE_include_directive : require
// Landmark loss, paper Eq. 14, as a weighted mean of squared pixel distances:
//   L = lambda / B * sum_b sum_i w_i |X[b, lm_i].xy - target[b,i]|^2 / sum_i w_i
// (the paper writes the L2 norm; the squared form has a gradient at zero and is what
// Deep3DFaceRecon optimises). Gradient, ADDED into gX (the caller zeroes gX first):
//   gX[b, lm_i].xy += lambda / B * 2 w_i (X - target) / sum_i w_i
// One workgroup; invocation t handles images t, t + 256, ... and, within an image, the
// landmarks in order, so a vertex used by two landmarks receives its gradients in a fixed
// order. The per-image losses go to img_loss[b]; their fixed-order tree sum to loss[0].
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer X { float x[]; };          // [B,V,3]
layout(std430, binding = 1) readonly buffer Lm { uint lm[]; };         // [L] or [B,L] vertex ids
layout(std430, binding = 2) readonly buffer Tg { float target[]; };    // [B,L,2] pixels
layout(std430, binding = 3) readonly buffer W { float w[]; };          // [L]
layout(std430, binding = 4) buffer GX { float gX[]; };                 // [B,V,3] (accumulated)
layout(std430, binding = 5) writeonly buffer IL { float img_loss[]; }; // [B]
layout(std430, binding = 6) writeonly buffer Loss { float loss[]; };   // [1]
// lm_stride: 0 (one list for all images) or L (a list per image).
layout(push_constant) uniform P { uint B; uint V; uint L; float lambda; uint lm_stride; } p;
shared float part[256];
void main() {
  const uint t = gl_LocalInvocationID.x;
  float wsum = 0.0;
  for (uint i = 0u; i < p.L; ++i) wsum += w[i];
  const float norm = p.lambda / (float(p.B) * wsum);
  float acc = 0.0;
  for (uint b = t; b < p.B; b += 256u) {
    float li = 0.0;
    for (uint i = 0u; i < p.L; ++i) {
      const uint o = (b * p.V + lm[b * p.lm_stride + i]) * 3u, q = (b * p.L + i) * 2u;
      const float dx = x[o] - target[q], dy = x[o + 1u] - target[q + 1u];
      li += w[i] * (dx * dx + dy * dy);
      gX[o] += norm * 2.0 * w[i] * dx;
      gX[o + 1u] += norm * 2.0 * w[i] * dy;
    }
    img_loss[b] = li / wsum;
    acc += norm * li;
  }
  part[t] = acc;
  barrier();
  for (uint s = 128u; s > 0u; s >>= 1u) {
    if (t < s) part[t] += part[t + s];
    barrier();
  }
  if (t == 0u) loss[0] = part[0];
}
