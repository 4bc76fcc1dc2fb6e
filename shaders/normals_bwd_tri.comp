#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of normals.comp, pass 2 of 3 (derivation in normals_bwd.comp): per triangle, its
// three corners' position gradients from gn_t = gm_a + gm_b + gm_c:
//   g_b = e2 x gn_t,  g_c = gn_t x e1,  g_a = -(g_b + g_c)   -> corner [B,T,3 corners,3]
// One invocation per (triangle, image).
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Pos { float P[]; };        // [B,V,3]
layout(std430, binding = 1) readonly buffer Tri { uint tri[]; };       // [T,3]
layout(std430, binding = 2) readonly buffer GMb { float GM[]; };       // [B,V,3]
layout(std430, binding = 3) writeonly buffer Cg { float corner[]; };   // [B,T,9]
layout(push_constant) uniform P_ { uint B; uint V; uint T; uint flip; } p;
vec3 pos(uint b, uint v) { const uint o = (b * p.V + v) * 3u; return vec3(P[o], P[o + 1u], P[o + 2u]); }
vec3 gm(uint b, uint v) { const uint o = (b * p.V + v) * 3u; return vec3(GM[o], GM[o + 1u], GM[o + 2u]); }
void main() {
  const uint b = gl_WorkGroupID.y, t = gl_GlobalInvocationID.x;
  if (t >= p.T) return;
  const uint ia = tri[3u * t], ib = tri[3u * t + 1u], ic = tri[3u * t + 2u];
  const vec3 a = pos(b, ia), e1 = pos(b, ib) - a, e2 = pos(b, ic) - a;
  const vec3 gt = gm(b, ia) + gm(b, ib) + gm(b, ic);
  const vec3 gb = cross(e2, gt), gc = cross(gt, e1), ga = -(gb + gc);
  const uint o = (b * p.T + t) * 9u;
  corner[o] = ga.x;
  corner[o + 1u] = ga.y;
  corner[o + 2u] = ga.z;
  corner[o + 3u] = gb.x;
  corner[o + 4u] = gb.y;
  corner[o + 5u] = gb.z;
  corner[o + 6u] = gc.x;
  corner[o + 7u] = gc.y;
  corner[o + 8u] = gc.z;
}
