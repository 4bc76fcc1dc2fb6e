#version 450
#extension GL_GOOGLE_include_directive : require
// Coefficient regulariser (paper Eq. 16, squared form): for x [B, n] and weight lambda,
//   L = lambda / B * sum x^2,  gx += 2 lambda / B * x  (ADDED into gx),
// and sq[i] = lambda / B * x[i]^2 for the deterministic sum (ops::sum) that gives L.
#include "common.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Xb { float x[]; };
layout(std430, binding = 1) buffer G { float g[]; };
layout(std430, binding = 2) writeonly buffer Sq { float sq[]; };
layout(push_constant) uniform P { uint n; float scale; } p;  // scale = lambda / B
void main() {
  const uint i = flat_group_id() * 256u + gl_LocalInvocationID.x;
  if (i >= p.n) return;
  const float v = x[i];
  g[i] += 2.0 * p.scale * v;
  sq[i] = p.scale * v * v;
}
