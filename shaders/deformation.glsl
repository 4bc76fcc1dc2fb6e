// Deformation gradients (Sumner and Popovic 2004), paper Eq. 15. For a triangle (v1, v2, v3)
// the frame is F = [v2 - v1, v3 - v1, n / sqrt(|n|)] with n = (v2 - v1) x (v3 - v1); the
// deformation gradient from a source triangle to a deformed one is G = F_def F_src^-1.
layout(push_constant) uniform DgPush {
  uint B, V, T, K, M, N;
  float lambda;
} p;

#include "vertex_block.glsl"  // padded_vertices: the bases' and masks' vertex stride

mat3 dg_frame(vec3 a, vec3 b, vec3 c) {
  const vec3 e1 = b - a, e2 = c - a, n = cross(e1, e2);
  const float len = length(n);
  return mat3(e1, e2, len > 0.0 ? n / sqrt(len) : vec3(0.0));  // columns
}

// Gradient of a scalar through the frame: given dL/dF (columns g1, g2, g3), the gradients of
// the three vertices (a, b, c). With e3 = n |n|^-1/2:
//   de3 = |n|^-1/2 (I - n n^T / (2 |n|^2)) dn,  dn = de1 x e2 + e1 x de2.
void dg_frame_grad(vec3 a, vec3 b, vec3 c, mat3 g, out vec3 ga, out vec3 gb, out vec3 gc) {
  const vec3 e1 = b - a, e2 = c - a, n = cross(e1, e2);
  const float len = length(n);
  vec3 g1 = g[0], g2 = g[1];
  if (len > 0.0) {
    const vec3 gn = (g[2] - n * (dot(n, g[2]) / (2.0 * len * len))) / sqrt(len);
    g1 += cross(e2, gn);
    g2 += cross(gn, e1);
  }
  gb = g1;
  gc = g2;
  ga = -(g1 + g2);
}
