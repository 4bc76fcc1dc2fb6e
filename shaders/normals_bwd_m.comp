#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of normals.comp, pass 1 of 3 (derivation in normals_bwd.comp):
//   gm_v = (gn_v - n_v (n_v . gn_v)) / |m_v|, m_v = the sum of the forward's face normals
// (normals_face.comp) in the forward's CSR order (so m_v is bit-identical to the forward's).
// One invocation per (vertex, image).
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer FN { float fn[]; };        // [B,T,3]
layout(std430, binding = 1) readonly buffer Off { uint off[]; };       // [V+1]
layout(std430, binding = 2) readonly buffer VT { uint vtx_tri[]; };    // [3T]
layout(std430, binding = 3) readonly buffer GN { float gN[]; };        // [B,V,3]
layout(std430, binding = 4) writeonly buffer GMb { float GM[]; };      // [B,V,3]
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
  const uint o = (b * p.V + v) * 3u;
  vec3 g = vec3(0.0);
  if (len > 0.0) {
    // With flip, out = F n, so dL/dn = F^T gN = F gN (F diagonal).
    const vec3 F = p.flip != 0u ? vec3(-1.0, 1.0, -1.0) : vec3(1.0);
    const vec3 n = m / len, gn = F * vec3(gN[o], gN[o + 1u], gN[o + 2u]);
    g = (gn - n * dot(n, gn)) / len;
  }
  GM[o] = g.x;
  GM[o + 1u] = g.y;
  GM[o + 2u] = g.z;
}
