// The padded vertex layout of the device model's bases (model/device_model.h), shared by the
// assembly, shading and deformation kernels. Include with: #include "vertex_block.glsl"
#ifndef AUFACE_VERTEX_BLOCK_GLSL
#define AUFACE_VERTEX_BLOCK_GLSL

// The bases' vertex stride: V rounded up to 4 (zero rows past V). Four consecutive vertices
// (a "block", 12 floats) are 3 vec4: block i of mode n is vec4s [n Q + 3 i, +3) with
// Q = 3 Vp / 4 vec4 per mode; a [K, Vp] table's block i of row k is vec4 k Vp / 4 + i.
uint padded_vertices(uint V) { return (V + 3u) & ~3u; }

// A block's 12 floats as its 3 vec4.
void block_vec4(float f[12], out vec4 a, out vec4 b, out vec4 c) {
  a = vec4(f[0], f[1], f[2], f[3]);
  b = vec4(f[4], f[5], f[6], f[7]);
  c = vec4(f[8], f[9], f[10], f[11]);
}

// A vec4 over the block's 4 vertices, spread onto the block's xyz packing: vertex r owns
// floats 3r .. 3r+2 of the 12, so the three vec4 see (v0 v0 v0 v1), (v1 v1 v2 v2), (v2 v3 v3 v3).
vec4 spread0(vec4 c) { return c.xxxy; }
vec4 spread1(vec4 c) { return c.yyzz; }
vec4 spread2(vec4 c) { return c.zwww; }
// The reverse: per-vertex sums of a product over the block's 12 floats.
vec4 gather_xyz(vec4 a, vec4 b, vec4 c) {
  return vec4(a.x + a.y + a.z, a.w + b.x + b.y, b.z + b.w + c.x, c.y + c.z + c.w);
}
// Vertex r (0..3) of a block whose 12 floats are the vec4 a, b, c (selects, so r may vary at
// run time without dynamic array indexing).
vec3 vertex_of(vec4 a, vec4 b, vec4 c, uint r) {
  return r == 0u ? a.xyz : (r == 1u ? vec3(a.w, b.xy) : (r == 2u ? vec3(b.zw, c.x) : c.yzw));
}

#endif
