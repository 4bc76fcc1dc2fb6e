// Albedo of a block of 4 vertices (paper Eq. 2), shared by shade.comp and shade_bwd_vertex.comp:
//   T[b,v] = Tbar[v] + sum_j delta[b,j] B_tex[j,v]
// as the block's 12 floats in 3 vec4 (vertex r owns floats 3r .. 3r+2; zeros past V). The
// basis is [A,Vp,3] in the padded layout (vertex_block.glsl), or per channel [A/3,Vp] (sh.glsl). Include after sh.glsl (push constants);
// the including kernel binds the mean, basis and delta at 0, 1, 2.
layout(std430, binding = 0) readonly buffer Tm { float tmean[]; };   // [V,3]
layout(std430, binding = 1) readonly buffer Tb { vec4 tbasis[]; };   // [A,Vp,3] or [A/3,Vp]
layout(std430, binding = 2) readonly buffer Dl { float delta[]; };   // [B,A]

void albedo_block(uint b, uint blk, out vec4 t0, out vec4 t1, out vec4 t2) {
  const uint v0 = 4u * blk, nf = 3u * min(4u, p.V - v0), Q = 3u * padded_vertices(p.V) / 4u;
  float m12[12];
  for (uint j = 0u; j < 12u; ++j) m12[j] = j < nf ? tmean[3u * v0 + j] : 0.0;
  block_vec4(m12, t0, t1, t2);
  if (p.per_channel != 0u) {  // one vec4 (the block's 4 vertices) per field; 3 modes per field
    const uint F = p.A / 3u, Q1 = padded_vertices(p.V) / 4u;
    for (uint f = 0u; f < F; ++f) {
      const vec3 d = vec3(delta[b * p.A + 3u * f], delta[b * p.A + 3u * f + 1u], delta[b * p.A + 3u * f + 2u]);
      const vec4 e = tbasis[f * Q1 + blk];
      t0 += spread0(e) * d.xyzx;
      t1 += spread1(e) * d.yzxy;
      t2 += spread2(e) * d.zxyz;
    }
    return;
  }
  for (uint j = 0u; j < p.A; ++j) {
    const float d = delta[b * p.A + j];
    const uint o = j * Q + 3u * blk;
    t0 += d * tbasis[o];
    t1 += d * tbasis[o + 1u];
    t2 += d * tbasis[o + 2u];
  }
}

