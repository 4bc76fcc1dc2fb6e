#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of project.comp, step 3 of 3 (derivation in project_bwd_shape.comp): one
// invocation per image turns the reductions into dL/d(pitch, yaw, roll, s, tx, ty).
#include "kernel_limits.h"
#include "project.glsl"
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Pose { float pose[]; };   // [B,6]
layout(std430, binding = 1) readonly buffer Red { float red[]; };     // [B,AUFACE_PROJECT_SCRATCH_PER_IMAGE]
layout(std430, binding = 2) writeonly buffer GP { float gpose[]; };   // [B,6]
float frob(mat3 a, mat3 b) { return dot(a[0], b[0]) + dot(a[1], b[1]) + dot(a[2], b[2]); }
void main() {
  const uint b = gl_GlobalInvocationID.x;
  if (b >= p.B) return;
  const uint q = 6u * b, r = AUFACE_PROJECT_SCRATCH_PER_IMAGE * b;
  const float pitch = pose[q], yaw = pose[q + 1u], roll = pose[q + 2u], s = pose[q + 3u];
  const mat3 M = from_rows(vec3(red[r], red[r + 1u], red[r + 2u]), vec3(red[r + 3u], red[r + 4u], red[r + 5u]),
                           vec3(red[r + 6u], red[r + 7u], red[r + 8u]));
  const mat3 Rx = rot_x(pitch), Ry = rot_y(yaw), Rz = rot_z(roll);
  const mat3 R = Rz * Rx * Ry;
  gpose[q] = s * frob(M, Rz * drot_x(pitch) * Ry);
  gpose[q + 1u] = s * frob(M, Rz * Rx * drot_y(yaw));
  gpose[q + 2u] = s * frob(M, drot_z(roll) * Rx * Ry);
  gpose[q + 3u] = frob(M, R);
  gpose[q + 4u] = red[r + 9u];
  gpose[q + 5u] = red[r + 10u];
}
