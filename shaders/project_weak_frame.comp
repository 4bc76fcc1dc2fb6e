#version 450
#extension GL_GOOGLE_include_directive : require
// The weak-perspective frame of projected points (ops/project.h, weak_frame_forward): X from a
// pinhole camera back to Xw = s D R (S - c) + t, the rotated shape in pixels, in which normals
// are the camera-frame normals (in X itself the perspective division shears them: several
// degrees at selfie distances). With rho = 1 + kappa z (the projection's factor, recovered
// from the depth):
//   Xw = (px + (u - px) / rho,  py + (v - py) / rho,  z / rho)
// kappa = 0 (weak perspective) gives Xw = X exactly. One invocation per (vertex, image).
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Cam { float camera[]; };  // [B,3]: kappa, px, py
layout(std430, binding = 1) readonly buffer In { float X[]; };        // [B,V,3]
layout(std430, binding = 2) writeonly buffer Out { float Xw[]; };     // [B,V,3]
layout(push_constant) uniform P { uint B, V; } p;
void main() {
  const uint b = gl_WorkGroupID.y, v = gl_GlobalInvocationID.x;
  if (v >= p.V) return;
  const uint o = (b * p.V + v) * 3u;
  const float k = camera[3u * b], px = camera[3u * b + 1u], py = camera[3u * b + 2u];
  const float q = 1.0 / max(1.0 + k * X[o + 2u], 1e-3), e = q - 1.0;  // e = 0 exactly for kappa = 0
  Xw[o] = X[o] + e * (X[o] - px);
  Xw[o + 1u] = X[o + 1u] + e * (X[o + 1u] - py);
  Xw[o + 2u] = X[o + 2u] * q;
}
