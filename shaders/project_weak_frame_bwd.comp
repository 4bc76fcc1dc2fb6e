#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of project_weak_frame.comp, in place: g holds dL/dXw and becomes dL/dX. With q = 1 / rho,
//   dL/du = q gx,  dL/dv = q gy,  dL/dz = q^2 (gz - kappa ((u - px) gx + (v - py) gy))
// (d(z q)/dz = q - kappa z q^2 = q^2). Identity for kappa = 0.
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Cam { float camera[]; };  // [B,3]
layout(std430, binding = 1) readonly buffer In { float X[]; };        // [B,V,3]
layout(std430, binding = 2) buffer G { float g[]; };                  // [B,V,3]
layout(push_constant) uniform P { uint B, V; } p;
void main() {
  const uint b = gl_WorkGroupID.y, v = gl_GlobalInvocationID.x;
  if (v >= p.V) return;
  const uint o = (b * p.V + v) * 3u;
  const float k = camera[3u * b], px = camera[3u * b + 1u], py = camera[3u * b + 2u];
  const float d = 1.0 + k * X[o + 2u], q = 1.0 / max(d, 1e-3);
  const vec3 gw = vec3(g[o], g[o + 1u], g[o + 2u]);
  const float gz = d > 1e-3 ? q * q * (gw.z - k * ((X[o] - px) * gw.x + (X[o + 1u] - py) * gw.y)) : q * gw.z;
  g[o] = q * gw.x;
  g[o + 1u] = q * gw.y;
  g[o + 2u] = gz;
}
