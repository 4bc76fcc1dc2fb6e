#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of raster_interpolate.comp, pass 2 of 2: fixed point (scale 2^32) to float.
//   g_attr[b,v,c] = gattr_fx / 2^32            (overwritten)
//   gX[b,v,0:2]  += gx_fx / 2^32               (accumulated: other losses add there too)
#include "raster.glsl"
#include "common.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer GAf { int64_t gattr_fx[]; };  // [B,V,C]
layout(std430, binding = 1) readonly buffer GXf { int64_t gx_fx[]; };     // [B,V,2]
layout(std430, binding = 2) writeonly buffer GA { float gattr[]; };       // [B,V,C]
layout(std430, binding = 3) buffer GX { float gX[]; };                    // [B,V,3]
const float INV = 1.0 / 4294967296.0;
void main() {
  const uint i = flat_group_id() * 256u + gl_LocalInvocationID.x;  // over B*V
  if (i >= p.B * p.V) return;
  for (uint c = 0u; c < p.C; ++c) gattr[i * p.C + c] = float(gattr_fx[i * p.C + c]) * INV;
  gX[3u * i] += float(gx_fx[2u * i]) * INV;
  gX[3u * i + 1u] += float(gx_fx[2u * i + 1u]) * INV;
}
