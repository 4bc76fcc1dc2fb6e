#version 450
#extension GL_GOOGLE_include_directive : require
// out[j] = sum_{r < rows} x[r * n + j], rows in ascending order: column sums of a [rows, n]
// matrix (ops::sum_rows). Sums split-K and per-chunk partials and bias gradients
// deterministically.
#include "common.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 1) writeonly buffer O { float o[]; };
layout(push_constant) uniform P { uint rows, n; } p;
void main() {
  const uint j = flat_group_id() * 256u + gl_LocalInvocationID.x;
  if (j >= p.n) return;
  float s = 0.0;
  for (uint r = 0u; r < p.rows; ++r) s += x[r * p.n + j];
  o[j] = s;
}
