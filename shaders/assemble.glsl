// Shared by assemble*.comp: the push-constant block and the model layout (face_model.h).
// Mirrored by ops/assemble.cpp (AssemblePush, static_assert on its size).
// (A kernel with its own push block defines ASSEMBLE_OWN_PUSH before including this.)
#ifndef ASSEMBLE_OWN_PUSH
layout(push_constant) uniform AssemblePush {
  uint B;  // images
  uint V;  // vertices
  uint N;  // identity modes
  uint M;  // expression shapes
  uint K;  // AUs
} p;
#endif

// The bases' vertex stride: V rounded up to 4 (model/device_model.h). Four consecutive
// vertices (a "block", 12 floats) are 3 vec4: block i of mode n is vec4s [n Q + 3 i, +3) with
// Q = 3 Vp / 4 vec4 per mode; the masks' block i of AU k is vec4 k Vp / 4 + i.
uint padded_vertices(uint V) { return (V + 3u) & ~3u; }

// A vec4 over the block's 4 vertices, spread onto the block's xyz packing: vertex r owns
// floats 3r .. 3r+2 of the 12, so the three vec4 see (v0 v0 v0 v1), (v1 v1 v2 v2), (v2 v3 v3 v3).
vec4 spread0(vec4 c) { return c.xxxy; }
vec4 spread1(vec4 c) { return c.yyzz; }
vec4 spread2(vec4 c) { return c.zwww; }
// The reverse: per-vertex sums of a product over the block's 12 floats.
vec4 gather_xyz(vec4 a, vec4 b, vec4 c) {
  return vec4(a.x + a.y + a.z, a.w + b.x + b.y, b.z + b.w + c.x, c.y + c.z + c.w);
}
