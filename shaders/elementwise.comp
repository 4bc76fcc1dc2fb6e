#version 450
#extension GL_GOOGLE_include_directive : require
// Elementwise layer ops over n floats (vec4 when the host says so is not needed: these are
// memory-bound and tiny next to the convolutions). mode:
//   0 relu:       y = max(a, 0)
//   1 add_relu:   y = max(a + b, 0)      (residual add then relu)
//   2 add:        y = a + b
//   3 relu_bwd:   y = b > 0 ? a : 0      (a = dy, b = the forward's output)
//   4 accumulate: y = y + a
#include "common.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer A { float a[]; };
layout(std430, binding = 1) readonly buffer B { float b[]; };
layout(std430, binding = 2) buffer Y { float y[]; };
layout(push_constant) uniform P { uint n, mode; } p;
// NaN stays NaN (GLSL's max(NaN, 0) may return 0), so a bad input reaches the NaN guard.
float relu(float x) { return x < 0.0 ? 0.0 : x; }
void main() {
  const uint base = flat_group_id() * 1024u + gl_LocalInvocationID.x;
  for (uint l = 0u; l < 4u; ++l) {
    const uint i = base + 256u * l;
    if (i >= p.n) return;
    float v;
    switch (p.mode) {
      case 0u: v = relu(a[i]); break;
      case 1u: v = relu(a[i] + b[i]); break;
      case 2u: v = a[i] + b[i]; break;
      case 3u: v = b[i] > 0.0 ? a[i] : 0.0; break;
      default: v = y[i] + a[i]; break;
    }
    y[i] = v;
  }
}
