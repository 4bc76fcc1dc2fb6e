#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of normals.comp. Derivation, with gn = dL/dn_v:
//   n = m / |m|  =>  gm_v = (gn - n (n . gn)) / |m|            (0 where |m| = 0)
//   m_v = sum_t n_t  =>  gn_t = sum over t's corners v of gm_v
//   n_t = e1 x e2, e1 = b - a, e2 = c - a:  d(e1 x e2) . g = de1 . (e2 x g) + de2 . (g x e1)
//     => g_b += e2 x gn_t,  g_c += gn_t x e1,  g_a -= (e2 x gn_t) + (gn_t x e1)
// Three passes, each element's work done once, from the forward's face normals
// (normals_face.comp): normals_bwd_m (gm per vertex), normals_bwd_tri (each triangle's three
// corner terms), then this kernel:
// vertex v adds its corners' terms, visiting its triangles in CSR order (entry e = 3 t +
// corner is also the corner term's index / 3). Deterministic, no atomics. gP is overwritten.
// One invocation per (vertex, image).
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Off { uint off[]; };       // [V+1]
layout(std430, binding = 1) readonly buffer VT { uint vtx_tri[]; };    // [3T]
layout(std430, binding = 2) readonly buffer Cg { float corner[]; };    // [B,T,9] from normals_bwd_tri
layout(std430, binding = 3) writeonly buffer GP { float gP[]; };       // [B,V,3]
layout(push_constant) uniform P_ { uint B; uint V; uint T; uint flip; } p;
void main() {
  const uint b = gl_WorkGroupID.y, v = gl_GlobalInvocationID.x;
  if (v >= p.V) return;
  vec3 acc = vec3(0.0);
  for (uint e = off[v]; e < off[v + 1u]; ++e) {
    const uint o = b * 9u * p.T + 3u * vtx_tri[e];
    acc += vec3(corner[o], corner[o + 1u], corner[o + 2u]);
  }
  const uint o = (b * p.V + v) * 3u;
  gP[o] = acc.x;
  gP[o + 1u] = acc.y;
  gP[o + 2u] = acc.z;
}
