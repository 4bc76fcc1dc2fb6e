#version 450
#extension GL_GOOGLE_include_directive : require
// Rigid transform and projection: weak perspective (paper Eq. 11, X = s Pr R (S - c) + t) or
// a pinhole camera, conventions in project.glsl. One invocation per (vertex, image): x = vertex, y = image.
#include "project.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Pose { float pose[]; };  // [B,6]
layout(std430, binding = 1) readonly buffer Cam { float camera[]; };  // [B,3]: kappa, px, py
layout(std430, binding = 2) readonly buffer Shape { float S[]; };    // [B,V,3]
layout(std430, binding = 3) writeonly buffer Out { float X[]; };     // [B,V,3]: u, v, depth
void main() {
  const uint b = gl_WorkGroupID.y, v = gl_GlobalInvocationID.x;
  if (v >= p.V) return;
  const uint q = 6u * b;
  const mat3 R = rotation(pose[q], pose[q + 1u], pose[q + 2u]);
  const uint o = (b * p.V + v) * 3u;
  const vec3 r = R * (vec3(S[o], S[o + 1u], S[o + 2u]) - vec3(p.cx, p.cy, p.cz));
  const vec3 x = project_point(r, pose[q + 3u], vec2(pose[q + 4u], pose[q + 5u]),
                               vec3(camera[3u * b], camera[3u * b + 1u], camera[3u * b + 2u]));
  X[o] = x.x;
  X[o + 1u] = x.y;
  X[o + 2u] = x.z;
}
