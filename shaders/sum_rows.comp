#version 450
#extension GL_GOOGLE_include_directive : require
// out[j] = scale * sum_{r < rows} x[r * n + j] (+ out[j] if accumulate), rows in ascending
// order: column sums of a [rows, n] matrix. Sums split-K partials and bias gradients
// deterministically.
#include "common.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 1) buffer O { float o[]; };
layout(push_constant) uniform P { uint rows, n, accumulate; float scale; } p;
void main() {
  const uint j = flat_group_id() * 256u + gl_LocalInvocationID.x;
  if (j >= p.n) return;
  float s = 0.0;
  for (uint r = 0u; r < p.rows; ++r) s += x[r * p.n + j];
  s *= p.scale;
  o[j] = p.accumulate != 0u ? o[j] + s : s;
}
