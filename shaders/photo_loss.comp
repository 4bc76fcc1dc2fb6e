#version 450
#extension GL_GOOGLE_include_directive : require
// Photometric loss, paper Eq. 13, with Deep3DFaceRecon's per-pixel norm:
//   A_p = mask_p * covered_p,  l_p = sqrt(|I_hat_p - I_p|^2 + 1e-8)
//   L = lambda * sum_p A_p l_p / max(sum_p A_p, 1)     (sums over the whole batch)
// mode 0: write A_p to terms[] (the host sums it: asum[0]);
// mode 1: write lambda A_p l_p / max(asum, 1) to terms[] (summed into the loss) and the
//         gradient g_p = lambda A_p (I_hat - I) / (l_p max(asum, 1)) to grad[] (overwritten).
// One invocation per pixel (x over B*H*W).
#include "common.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Rd { float rendered[]; };  // [B,H,W,3]
layout(std430, binding = 1) readonly buffer Tg { float target[]; };    // [B,H,W,3]
layout(std430, binding = 2) readonly buffer Mk { float mask[]; };      // [B,H,W]
layout(std430, binding = 3) readonly buffer Ra { vec4 rast[]; };       // [B,H,W,4]
layout(std430, binding = 4) readonly buffer As { float asum[]; };      // [1]
layout(std430, binding = 5) writeonly buffer Te { float terms[]; };    // [B*H*W]
layout(std430, binding = 6) writeonly buffer Gr { float grad[]; };     // [B,H,W,3]
layout(push_constant) uniform P { uint n; uint mode; float lambda; } p;
void main() {
  const uint i = flat_group_id() * 256u + gl_LocalInvocationID.x;
  if (i >= p.n) return;
  const float A = rast[i].w > 0.0 ? mask[i] : 0.0;
  if (p.mode == 0u) {
    terms[i] = A;
    return;
  }
  const vec3 d = vec3(rendered[3u * i], rendered[3u * i + 1u], rendered[3u * i + 2u]) -
                 vec3(target[3u * i], target[3u * i + 1u], target[3u * i + 2u]);
  const float l = sqrt(dot(d, d) + 1e-8);
  const float norm = p.lambda / max(asum[0], 1.0);
  terms[i] = norm * A * l;
  const vec3 g = norm * A * d / l;
  grad[3u * i] = g.x;
  grad[3u * i + 1u] = g.y;
  grad[3u * i + 2u] = g.z;
}
