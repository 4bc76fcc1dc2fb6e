#version 450
#extension GL_GOOGLE_include_directive : require
// Vertex normals, pass 1 (normals.comp is pass 2): the face normals n_t = (b - a) x (c - a) of
// every triangle, once (a vertex's sum then reads 3 floats per triangle instead of its 3
// corners' 9 positions and indices). The forward keeps them for the backward
// (normals_bwd_m.comp), which sums them again in the forward's order.
// One invocation per (triangle, image).
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Pos { float P[]; };        // [B,V,3]
layout(std430, binding = 1) readonly buffer Tri { uint tri[]; };       // [T,3]
layout(std430, binding = 2) writeonly buffer FN { float fn[]; };       // [B,T,3]
layout(push_constant) uniform P_ { uint B; uint V; uint T; uint flip; } p;
vec3 pos(uint b, uint v) { const uint o = (b * p.V + v) * 3u; return vec3(P[o], P[o + 1u], P[o + 2u]); }
void main() {
  const uint b = gl_WorkGroupID.y, t = gl_GlobalInvocationID.x;
  if (t >= p.T) return;
  const vec3 a = pos(b, tri[3u * t]), bb = pos(b, tri[3u * t + 1u]), c = pos(b, tri[3u * t + 2u]);
  const vec3 n = cross(bb - a, c - a);
  const uint o = (b * p.T + t) * 3u;
  fn[o] = n.x;
  fn[o + 1u] = n.y;
  fn[o + 2u] = n.z;
}
