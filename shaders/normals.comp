#version 450
#extension GL_GOOGLE_include_directive : require
// Area-weighted vertex normals, pass 2 of 2 (pass 1: normals_face.comp writes every
// triangle's n_t = (b - a) x (c - a) once; its length is twice the area, so the sum weighs by
// area): vertex v: m_v = sum over the triangles around v of n_t, normal n_v = m_v / |m_v| (0
// for an isolated vertex). Deterministic: each vertex gathers its triangles in the fixed order
// of the CSR list vtx_tri (entries 3 t + corner, built on the host), no atomics; the backward
// (normals_bwd_m.comp) sums the same face normals in the same order.
// flip = 1 (positions in image space from project.comp: u right, v DOWN, depth): the normal
// is returned in the camera frame (x right, y up, z toward the camera). Image space mirrors y,
// which turns cross products into -diag(1,-1,1) times the camera-frame ones, so
// n_camera = F n_image with F = diag(-1, 1, -1).
// One invocation per (vertex, image).
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer FN { float fn[]; };        // [B,T,3]
layout(std430, binding = 1) readonly buffer Off { uint off[]; };       // [V+1]
layout(std430, binding = 2) readonly buffer VT { uint vtx_tri[]; };    // [3T]
layout(std430, binding = 3) writeonly buffer Nrm { float Nout[]; };    // [B,V,3]
layout(push_constant) uniform P_ { uint B; uint V; uint T; uint flip; } p;
void main() {
  const uint b = gl_WorkGroupID.y, v = gl_GlobalInvocationID.x;
  if (v >= p.V) return;
  vec3 m = vec3(0.0);
  for (uint e = off[v]; e < off[v + 1u]; ++e) {
    const uint o = (b * p.T + vtx_tri[e] / 3u) * 3u;
    m += vec3(fn[o], fn[o + 1u], fn[o + 2u]);
  }
  const float len = length(m);
  vec3 n = len > 0.0 ? m / len : vec3(0.0);
  if (p.flip != 0u) n *= vec3(-1.0, 1.0, -1.0);
  const uint o = (b * p.V + v) * 3u;
  Nout[o] = n.x;
  Nout[o + 1u] = n.y;
  Nout[o + 2u] = n.z;
}
