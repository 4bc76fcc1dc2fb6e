#version 450
#extension GL_GOOGLE_include_directive : require
// Global average pooling over each plane and its backward. mode 0: y[plane] = mean of
// x[plane, :] (sequential, fixed order); mode 1: dx[plane, i] = dy[plane] / HW (overwrites).
// Dispatch mode 0: ceil(planes / 256) groups; mode 1: ceil(planes * HW / 256) groups (folded).
#include "common.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer A { float a[]; };
layout(std430, binding = 1) writeonly buffer B { float b[]; };
layout(push_constant) uniform P { uint planes, HW, mode; } p;
void main() {
  const uint i = flat_group_id() * 256u + gl_LocalInvocationID.x;
  if (p.mode == 0u) {
    if (i >= p.planes) return;
    float s = 0.0;
    for (uint k = 0u; k < p.HW; ++k) s += a[i * p.HW + k];
    b[i] = s / float(p.HW);
  } else {
    if (i >= p.planes * p.HW) return;
    b[i] = a[i / p.HW] / float(p.HW);
  }
}
