#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of project.comp, step 2 of 2 (derivation in project_bwd_reduce.comp): one
// invocation per image adds each reduction's partials in index order and turns the sums into
// dL/d(pitch, yaw, roll, s, tx, ty).
#include "kernel_limits.h"
#include "project.glsl"
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Pose { float pose[]; };   // [B,6]
layout(std430, binding = 1) readonly buffer Red { float red[]; };     // [B,AUFACE_PROJECT_SCRATCH_PER_IMAGE(V)]
layout(std430, binding = 2) writeonly buffer GP { float gpose[]; };   // [B,6]
float frob(mat3 a, mat3 b) { return dot(a[0], b[0]) + dot(a[1], b[1]) + dot(a[2], b[2]); }
void main() {
  const uint b = gl_GlobalInvocationID.x;
  if (b >= p.B) return;
  const uint q = 6u * b, parts = AUFACE_PROJECT_PARTS(p.V), r = AUFACE_PROJECT_SCRATCH_PER_IMAGE(p.V) * b;
  float sum[11];
  for (uint i = 0u; i < 11u; ++i) {
    float a = 0.0;
    for (uint j = 0u; j < parts; ++j) a += red[r + i * parts + j];
    sum[i] = a;
  }
  const float pitch = pose[q], yaw = pose[q + 1u], roll = pose[q + 2u], s = pose[q + 3u];
  const mat3 M = from_rows(vec3(sum[0], sum[1], sum[2]), vec3(sum[3], sum[4], sum[5]), vec3(sum[6], sum[7], sum[8]));
  const mat3 Rx = rot_x(pitch), Ry = rot_y(yaw), Rz = rot_z(roll);
  const mat3 R = Rz * Rx * Ry;
  gpose[q] = s * frob(M, Rz * drot_x(pitch) * Ry);
  gpose[q + 1u] = s * frob(M, Rz * Rx * drot_y(yaw));
  gpose[q + 2u] = s * frob(M, drot_z(roll) * Rx * Ry);
  gpose[q + 3u] = frob(M, R);
  gpose[q + 4u] = sum[9];
  gpose[q + 5u] = sum[10];
}
