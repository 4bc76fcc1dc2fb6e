#version 450
#extension GL_GOOGLE_include_directive : require
// y += alpha * x over n4 vec4s (the host uses it when the element count is a multiple of 4
// and both views are 16-byte aligned). 4 vec4 per invocation, strided by the group size.
#include "common.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer X { vec4 x[]; };
layout(std430, binding = 1) buffer Y { vec4 y[]; };
layout(push_constant) uniform P { uint n4; float alpha; } p;
void main() {
  const uint base = flat_group_id() * 1024u + gl_LocalInvocationID.x;
  for (uint k = 0u; k < 4u; ++k) {
    const uint i = base + k * 256u;
    if (i < p.n4) y[i] += p.alpha * x[i];
  }
}
