// Shared by the rasterizer kernels. Image space: pixel (x, y) covers [x, x+1) x [y, y+1),
// its centre is (x + 0.5, y + 0.5); y grows downward. Vertex positions X[b,v] = (u, v, depth)
// come from project.comp; larger depth is nearer the camera.
// Barycentrics of q in triangle (p0, p1, p2): E_i = cross(p_{i+1} - q, p_{i+2} - q),
// D = E_0 + E_1 + E_2 = cross(p1 - p0, p2 - p0), b_i = E_i / D.
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
layout(push_constant) uniform RasterPush {
  uint B, V, T, W, H;
  uint cull;  // 1: drop back faces (clockwise on screen = counter-clockwise in the model, seen from behind)
  uint C;     // interpolate: attribute channels
} p;

float cross2(vec2 a, vec2 b) { return a.x * b.y - a.y * b.x; }

// Depth and triangle packed so that an unsigned 64-bit minimum keeps the nearest surface and,
// at equal depth, the lower triangle id: deterministic whatever the order of writes.
uint64_t pack_depth(float depth, uint tri) {
  const uint bits = floatBitsToUint(-depth);
  const uint ordered = (bits & 0x80000000u) != 0u ? ~bits : (bits | 0x80000000u);
  return (uint64_t(ordered) << 32) | uint64_t(tri + 1u);
}
