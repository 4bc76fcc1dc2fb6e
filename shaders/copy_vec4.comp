#version 450
#extension GL_GOOGLE_include_directive : require
// dst = src over n4 vec4s: the bandwidth ceiling of a shader copy.
#include "common.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer S { vec4 src[]; };
layout(std430, binding = 1) writeonly buffer D { vec4 dst[]; };
layout(push_constant) uniform P { uint n4; } p;
void main() {
  const uint base = flat_group_id() * 1024u + gl_LocalInvocationID.x;
  for (uint k = 0u; k < 4u; ++k) {
    const uint i = base + k * 256u;
    if (i < p.n4) dst[i] = src[i];
  }
}
