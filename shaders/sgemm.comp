#version 450
// auface-variant: cpu
// C = alpha * A B + beta * C, row-major: A is M x K (row stride lda), B is K x N (ldb),
// C is M x N (ldc). Tiles of 64 x 64 per workgroup, 16 x 16 invocations, each computing a
// 4 x 4 block (rows ty + 16 i, columns tx + 16 j) from 16-deep slices of A and B staged in
// shared memory (the GPU build).
// Dispatch: x = ceil(N / 64), y = ceil(M / 64), both builds.
// The cpu build (AUFACE_CPU_BUILD; shaders/gemm_core.glsl says why) stages nothing: 8
// subgroups of 8 lanes; subgroup s owns rows 8 s .. + 7 of the tile, lane l reads row 8 s + l
// of A as vec4 along K and broadcasts it, and owns columns 8 l .. + 7 of B (two vec4 per
// depth). It needs K and N to be multiples of 4 (ops::gemm sends other shapes to
// sgemm_strided). 11-14 GFLOP/s against 6.9 for the staged core on llvmpipe (docs/render.md).
#ifdef AUFACE_CPU_BUILD
#extension GL_GOOGLE_include_directive : require
#include "gemm_broadcast.glsl"
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer A { vec4 a4[]; };
layout(std430, binding = 1) readonly buffer B { vec4 b4[]; };
layout(std430, binding = 2) buffer C { float c[]; };
layout(push_constant) uniform P { uint M, N, K, lda, ldb, ldc; float alpha, beta; } p;

void main() {
  const uint lane = gl_SubgroupInvocationID;
  const uint r0 = gl_WorkGroupID.y * 64u + gl_SubgroupID * 8u, c0 = gl_WorkGroupID.x * 64u;
  const uint arow = min(r0 + lane, p.M - 1u) * (p.lda / 4u);
  const uint ldb4 = p.ldb / 4u, last4 = p.N / 4u - 1u;  // columns past N read the last vec4
  const uint b0i = min((c0 + 8u * lane) / 4u, last4), b1i = min((c0 + 8u * lane) / 4u + 1u, last4);
  float acc[8][8];
  for (uint i = 0u; i < 8u; ++i)
    for (uint j = 0u; j < 8u; ++j) acc[i][j] = 0.0;
  for (uint k4 = 0u; k4 < p.K / 4u; ++k4) {
    const vec4 av4 = a4[arow + k4];
    for (uint kk = 0u; kk < 4u; ++kk) {
      const uint brow = (4u * k4 + kk) * ldb4;
      GEMM_BROADCAST_FMA(acc, av4[kk], b4[brow + b0i], b4[brow + b1i]);
    }
  }
  for (uint i = 0u; i < 8u; ++i) {
    const uint r = r0 + i;
    if (r >= p.M) continue;
    for (uint j = 0u; j < 8u; ++j) {
      const uint col = c0 + 8u * lane + j;
      if (col >= p.N) continue;
      const uint idx = r * p.ldc + col;
      c[idx] = p.beta == 0.0 ? p.alpha * acc[i][j] : p.alpha * acc[i][j] + p.beta * c[idx];
    }
  }
}
#else
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer A { float a[]; };
layout(std430, binding = 1) readonly buffer B { float b[]; };
layout(std430, binding = 2) buffer C { float c[]; };
layout(push_constant) uniform P { uint M, N, K, lda, ldb, ldc; float alpha, beta; } p;

const uint TM = 64u, TN = 64u, TK = 16u;
shared float As[TK][TM + 1u];  // As[k][m], padded against bank conflicts on GPUs
shared float Bs[TK][TN];

void main() {
  const uint tid = gl_LocalInvocationID.x;
  const uint tx = tid % 16u, ty = tid / 16u;
  const uint row0 = gl_WorkGroupID.y * TM, col0 = gl_WorkGroupID.x * TN;
  float acc[4][4];
  for (uint i = 0u; i < 4u; ++i)
    for (uint j = 0u; j < 4u; ++j) acc[i][j] = 0.0;

  for (uint k0 = 0u; k0 < p.K; k0 += TK) {
    // Stage A[row0 .. +64, k0 .. +16] and B[k0 .. +16, col0 .. +64]: 1024 values each, 4 per invocation.
    for (uint l = 0u; l < 4u; ++l) {
      const uint e = tid + l * 256u;
      const uint am = e / TK, ak = e % TK;  // consecutive invocations read along K of a row of A
      const uint gr = row0 + am, gk = k0 + ak;
      As[ak][am] = (gr < p.M && gk < p.K) ? a[gr * p.lda + gk] : 0.0;
      const uint bk = e / TN, bn = e % TN;  // consecutive invocations read along a row of B
      const uint gk2 = k0 + bk, gc = col0 + bn;
      Bs[bk][bn] = (gk2 < p.K && gc < p.N) ? b[gk2 * p.ldb + gc] : 0.0;
    }
    barrier();
    for (uint k = 0u; k < TK; ++k) {
      float ar[4], br[4];
      for (uint i = 0u; i < 4u; ++i) ar[i] = As[k][ty + 16u * i];
      for (uint j = 0u; j < 4u; ++j) br[j] = Bs[k][tx + 16u * j];
      for (uint i = 0u; i < 4u; ++i)
        for (uint j = 0u; j < 4u; ++j) acc[i][j] += ar[i] * br[j];
    }
    barrier();
  }
  for (uint i = 0u; i < 4u; ++i) {
    const uint r = row0 + ty + 16u * i;
    if (r >= p.M) continue;
    for (uint j = 0u; j < 4u; ++j) {
      const uint col = col0 + tx + 16u * j;
      if (col >= p.N) continue;
      const uint idx = r * p.ldc + col;
      c[idx] = p.beta == 0.0 ? p.alpha * acc[i][j] : p.alpha * acc[i][j] + p.beta * c[idx];
    }
  }
}
#endif
