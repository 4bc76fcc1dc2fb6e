#version 450
#extension GL_GOOGLE_include_directive : require
// Pass 1 of the global gradient norm: partial[g] = sum of x^2 over group g's chunk of
// `chunk` elements, fixed order. A NaN or Inf anywhere makes its partial non-finite.
#include "common.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 1) writeonly buffer Part { float part[]; };
layout(push_constant) uniform P { uint n, chunk, groups; } p;
shared float red[256];
void main() {
  const uint g = flat_group_id(), tid = gl_LocalInvocationID.x;
  if (g >= p.groups) return;
  const uint begin = g * p.chunk, end = min(begin + p.chunk, p.n);
  float s = 0.0;
  for (uint i = begin + tid; i < end; i += 256u) s += x[i] * x[i];
  red[tid] = s;
  barrier();
  for (uint w = 128u; w > 0u; w >>= 1u) {
    if (tid < w) red[tid] += red[tid + w];
    barrier();
  }
  if (tid == 0u) part[g] = red[0];
}
