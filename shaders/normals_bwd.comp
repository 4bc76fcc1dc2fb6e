#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of normals.comp. Derivation, with gn = dL/dn_v:
//   n = m / |m|  =>  gm_v = (gn - n (n . gn)) / |m|            (0 where |m| = 0)
//   m_v = sum_t n_t  =>  gn_t = sum over t's corners v of gm_v
//   n_t = e1 x e2, e1 = b - a, e2 = c - a:  d(e1 x e2) . g = de1 . (e2 x g) + de2 . (g x e1)
//     => g_b += e2 x gn_t,  g_c += gn_t x e1,  g_a -= (e2 x gn_t) + (gn_t x e1)
// Two passes: normals_bwd_m.comp writes gm per vertex (recomputing m from the positions;
// recomputing gm per corner here instead would redo each vertex's sum 18 times), then this
// kernel gathers: vertex v visits its triangles in CSR order and adds its corner's term.
// Deterministic, no atomics. gP is overwritten. One invocation per (vertex, image).
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Pos { float P[]; };        // [B,V,3]
layout(std430, binding = 1) readonly buffer Tri { uint tri[]; };       // [T,3]
layout(std430, binding = 2) readonly buffer Off { uint off[]; };       // [V+1]
layout(std430, binding = 3) readonly buffer VT { uint vtx_tri[]; };    // [3T]
layout(std430, binding = 4) readonly buffer GMb { float GM[]; };       // [B,V,3] from normals_bwd_m
layout(std430, binding = 5) writeonly buffer GP { float gP[]; };       // [B,V,3]
layout(push_constant) uniform P_ { uint B; uint V; uint T; uint flip; } p;
vec3 pos(uint b, uint v) { const uint o = (b * p.V + v) * 3u; return vec3(P[o], P[o + 1u], P[o + 2u]); }
vec3 gm(uint b, uint u) { const uint o = (b * p.V + u) * 3u; return vec3(GM[o], GM[o + 1u], GM[o + 2u]); }
void main() {
  const uint b = gl_WorkGroupID.y, v = gl_GlobalInvocationID.x;
  if (v >= p.V) return;
  vec3 acc = vec3(0.0);
  for (uint e = off[v]; e < off[v + 1u]; ++e) {
    const uint t = vtx_tri[e] / 3u, corner = vtx_tri[e] % 3u;
    const uint ia = tri[3u * t], ib = tri[3u * t + 1u], ic = tri[3u * t + 2u];
    const vec3 a = pos(b, ia), bb = pos(b, ib), c = pos(b, ic);
    const vec3 gt = gm(b, ia) + gm(b, ib) + gm(b, ic);
    const vec3 e1 = bb - a, e2 = c - a;
    const vec3 gb = cross(e2, gt), gc = cross(gt, e1);
    acc += corner == 0u ? -(gb + gc) : (corner == 1u ? gb : gc);
  }
  const uint o = (b * p.V + v) * 3u;
  gP[o] = acc.x;
  gP[o + 1u] = acc.y;
  gP[o + 2u] = acc.z;
}
