#version 450
#extension GL_GOOGLE_include_directive : require
// y[i] += alpha * x[i] for i < n. Each invocation handles 4 elements, strided by the
// workgroup size so that neighbouring invocations touch neighbouring addresses.
#include "common.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 1) buffer Y { float y[]; };
layout(push_constant) uniform P { uint n; float alpha; } p;
void main() {
  const uint base = flat_group_id() * 1024u + gl_LocalInvocationID.x;
  for (uint k = 0u; k < 4u; ++k) {
    const uint i = base + k * 256u;
    if (i < p.n) y[i] += p.alpha * x[i];
  }
}
