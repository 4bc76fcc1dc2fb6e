#version 450
#extension GL_GOOGLE_include_directive : require
// Photometric loss, paper Eq. 13, with Deep3DFaceRecon's per-pixel norm:
//   A_p = mask_p * covered_p,  l_p = sqrt(|I_hat_p - I_p|^2 + 1e-8)
//   L = lambda * sum_p A_p l_p / max(sum_p A_p, 1)     (sums over the whole batch)
// Invocation j owns 4 pixels, i = 1024 (j / 256) + 256 k + j % 256 for k = 0..3 (a group of
// 256 reads 1024 consecutive pixels), adds their values in that order and writes one partial,
// part[j] (no barriers: on lavapipe a group's barrier switches all of its invocations, and a
// shared-memory tree per group cost more than the pass):
// mode 0: part[j] = sum of A_p (the host sums the partials into asum[0]);
// mode 1: part[j] = sum of lambda A_p l_p / max(asum, 1) (the host sums them into the loss), and
//         the gradient g_p = lambda A_p (I_hat - I) / (l_p max(asum, 1)) to grad[] (overwritten).
// Fixed orders throughout: the results are bit-identical run to run.
#include "common.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Rd { float rendered[]; };  // [B,H,W,3]
layout(std430, binding = 1) readonly buffer Tg { float target[]; };    // [B,H,W,3]
layout(std430, binding = 2) readonly buffer Mk { float mask[]; };      // [B,H,W]
layout(std430, binding = 3) readonly buffer Ra { vec4 rast[]; };       // [B,H,W,4]
layout(std430, binding = 4) readonly buffer As { float asum[]; };      // [1]
layout(std430, binding = 5) writeonly buffer Pa { float part[]; };     // [parts] = [256 ceil(n / 1024)]
layout(std430, binding = 6) writeonly buffer Gr { float grad[]; };     // [B,H,W,3]
layout(push_constant) uniform P { uint n; uint parts; uint mode; float lambda; } p;
void main() {
  const uint j = flat_group_id() * 256u + gl_LocalInvocationID.x;  // this invocation's partial
  if (j >= p.parts) return;
  const float norm = p.mode == 0u ? 0.0 : p.lambda / max(asum[0], 1.0);
  float acc = 0.0;
  for (uint k = 0u; k < 4u; ++k) {
    const uint i = (j / 256u) * 1024u + 256u * k + j % 256u, ic = min(i, p.n - 1u);
    const float A = i < p.n && rast[ic].w > 0.0 ? mask[ic] : 0.0;
    if (p.mode == 0u) {
      acc += A;
    } else {
      const vec3 d = vec3(rendered[3u * ic], rendered[3u * ic + 1u], rendered[3u * ic + 2u]) -
                     vec3(target[3u * ic], target[3u * ic + 1u], target[3u * ic + 2u]);
      const float l = sqrt(dot(d, d) + 1e-8);
      acc += norm * A * l;
      const vec3 gr = norm * A * d / l;
      if (i < p.n) {
        grad[3u * i] = gr.x;
        grad[3u * i + 1u] = gr.y;
        grad[3u * i + 2u] = gr.z;
      }
    }
  }
  part[j] = acc;
}
