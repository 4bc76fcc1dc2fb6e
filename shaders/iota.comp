#version 450
#extension GL_GOOGLE_include_directive : require
// out[i] = start + i for i < n (index buffers; also exercises grids folded into y).
#include "common.glsl"
layout(local_size_x = 64) in;
layout(std430, binding = 0) writeonly buffer O { uint out_[]; };
layout(push_constant) uniform P { uint n; uint start; } p;
void main() {
  const uint i = flat_group_id() * 64u + gl_LocalInvocationID.x;
  if (i < p.n) out_[i] = p.start + i;
}
