#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_shader_atomic_int64 : require
// Backward of raster_interpolate.comp, pass 1 of 2: per pixel, scatter
//   g_attr[b, v_i, c] += b_i g[c]                                  (i = 0, 1, 2)
//   g_p_k = (sum_i gb_i dE_i/dp_k - (sum_i gb_i b_i) dD/dp_k) / D,  gb_i = sum_c g[c] attr[v_i, c]
// with the barycentrics of raster.glsl: b_i = E_i / D, E_i = cross(p_{i+1} - q, p_{i+2} - q),
//   dE_i/dp_{i+1} = (w.y, -w.x) for w = p_{i+2} - q,  dE_i/dp_{i+2} = (-w.y, w.x) for w = p_{i+1} - q,
//   dD/dp_k = sum_i dE_i/dp_k  (q is the fixed pixel centre).
// These are the interior gradients (nvdiffrast's interpolate); silhouette gradients would come
// from a separate antialiasing op. Sums over pixels use 64-bit integer atomics on values in
// fixed point (scale 2^32, round to nearest): integer addition is associative, so the result is
// bit-identical whatever the order. Pass 2 (raster_interpolate_bwd_resolve.comp) converts.
#include "raster.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer At { float attr[]; };   // [B,V,C]
layout(std430, binding = 1) readonly buffer Xb { float X[]; };      // [B,V,3]
layout(std430, binding = 2) readonly buffer Tri { uint tri[]; };    // [T,3]
layout(std430, binding = 3) readonly buffer R { vec4 rast[]; };     // [B,H,W,4]
layout(std430, binding = 4) readonly buffer G { float gout[]; };    // [B,H,W,C]
layout(std430, binding = 5) buffer GA { int64_t gattr_fx[]; };      // [B,V,C] fixed point
layout(std430, binding = 6) buffer GX { int64_t gx_fx[]; };         // [B,V,2] fixed point
const float FX = 4294967296.0;
int64_t fx(float v) { return int64_t(round(v * FX)); }
void main() {
  const uint b = gl_WorkGroupID.y, i = gl_WorkGroupID.x * 256u + gl_LocalInvocationID.x;
  if (i >= p.W * p.H) return;
  const uint pix = b * p.W * p.H + i;
  const vec4 r = rast[pix];
  const uint id = uint(r.w);
  if (id == 0u) return;
  const uint t = id - 1u;
  uint v[3];
  vec2 q[3];
  for (uint k = 0u; k < 3u; ++k) {
    v[k] = tri[3u * t + k];
    const uint o = (b * p.V + v[k]) * 3u;
    q[k] = vec2(X[o], X[o + 1u]);
  }
  const float w3[3] = float[3](r.x, r.y, 1.0 - r.x - r.y);
  float gb[3] = float[3](0.0, 0.0, 0.0);
  for (uint c = 0u; c < p.C; ++c) {
    const float g = gout[pix * p.C + c];
    for (uint k = 0u; k < 3u; ++k) {
      const uint a = (b * p.V + v[k]) * p.C + c;
      gb[k] += g * attr[a];
      atomicAdd(gattr_fx[a], fx(w3[k] * g));
    }
  }
  const vec2 c = vec2(float(i % p.W), float(i / p.W)) + 0.5;
  const float D = cross2(q[1] - q[0], q[2] - q[0]);
  vec2 dE[3][3];  // dE[i][k] = dE_i / dp_k
  for (uint ii = 0u; ii < 3u; ++ii) {
    const uint k1 = (ii + 1u) % 3u, k2 = (ii + 2u) % 3u;
    const vec2 w2 = q[k2] - c, w1 = q[k1] - c;
    dE[ii][ii] = vec2(0.0);
    dE[ii][k1] = vec2(w2.y, -w2.x);
    dE[ii][k2] = vec2(-w1.y, w1.x);
  }
  const float gbb = gb[0] * w3[0] + gb[1] * w3[1] + gb[2] * w3[2];
  for (uint k = 0u; k < 3u; ++k) {
    const vec2 dD = dE[0][k] + dE[1][k] + dE[2][k];
    const vec2 gp = (gb[0] * dE[0][k] + gb[1] * dE[1][k] + gb[2] * dE[2][k] - gbb * dD) / D;
    const uint o = (b * p.V + v[k]) * 2u;
    atomicAdd(gx_fx[o], fx(gp.x));
    atomicAdd(gx_fx[o + 1u], fx(gp.y));
  }
}
