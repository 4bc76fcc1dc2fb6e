// Tiled GEMM core shared by sgemm_strided, conv_fwd, conv_dgrad and conv_wgrad: a workgroup
// computes a 64 x 64 tile of C = A B in 16-deep slices, depth in fixed ascending order
// (deterministic). Two builds of every includer:
//   GPU (default): 256 invocations, each a 4 x 4 register block (rows ty + 16 i, columns
//     tx + 16 j); A and B staged in shared memory and read back one float at a time.
//   CPU (AUFACE_CPU_BUILD, the `cpu` variant the host picks on CPU devices with 8-wide
//     subgroups, e.g. lavapipe on AVX2): 64 invocations = 8 subgroups of 8; subgroup s owns
//     rows 8 s .. 8 s + 7, lane l owns columns 8 l .. 8 l + 7, an 8 x 8 block. Only B is
//     staged; per depth each lane reads its own A row's value directly and broadcasts it to
//     the subgroup (gemm_broadcast.glsl), and reads two vec4 of B: 64 FMAs per three reads
//     instead of 16 per eight. On llvmpipe every memory access is a per-lane loop, so reads
//     per FMA set the speed (docs/render.md, "GEMM on lavapipe").
// The includer defines, before including this file:
//   float load_a(uint row, uint k);   // A[row, k], 0 outside the matrix
//   float load_b(uint k, uint col);   // B[k, col], 0 outside the matrix
// and declares `layout(local_size_x = GEMM_THREADS) in;` after it. In both builds each
// invocation stages the same B column (col0 + tid % 64) on every slice, so includers that
// decode a column (a pixel) expensively may precompute it once per invocation; the GPU build
// also stages the same A depth offset (tid % 16), the CPU build reads A at row
// gemm_row(row0, 0) + lane for every depth. The accumulator block is
// float acc[GEMM_RI][GEMM_CJ]; element (i, j) belongs to row gemm_row(row0, i) and column
// gemm_col(col0, j). Index decoding uses fdiv() from common.glsl (include it first).
#ifndef AUFACE_GEMM_CORE_GLSL
#define AUFACE_GEMM_CORE_GLSL

const uint GEMM_TM = 64u, GEMM_TN = 64u, GEMM_TK = 16u;

#ifdef AUFACE_CPU_BUILD
#include "gemm_broadcast.glsl"
#define GEMM_THREADS 64
#define GEMM_RI 8u
#define GEMM_CJ 8u
shared vec4 gemm_Bs[GEMM_TK][GEMM_TN / 4u];  // B[k0 + k, col0 + 4 q .. + 3]

void gemm_accumulate(uint row0, uint col0, uint k_begin, uint k_end, inout float acc[GEMM_RI][GEMM_CJ]) {
  const uint tid = gl_LocalInvocationID.x;
  const uint arow = row0 + gl_SubgroupID * 8u + gl_SubgroupInvocationID, bcol = 2u * gl_SubgroupInvocationID;
  for (uint k0 = k_begin; k0 < k_end; k0 += GEMM_TK) {
    for (uint l = 0u; l < GEMM_TK; ++l) {
      const uint gk = k0 + l;  // e = tid + 64 l: bk = e / 64 = l, bn = e % 64 = tid
      gemm_Bs[l][tid / 4u][tid % 4u] = gk < k_end ? load_b(gk, col0 + tid) : 0.0;
    }
    barrier();
    for (uint k = 0u; k < GEMM_TK; ++k) {
      const uint gk = k0 + k;
      const float av = gk < k_end ? load_a(arow, gk) : 0.0;  // read directly: no other lane needs it
      GEMM_BROADCAST_FMA(acc, av, gemm_Bs[k][bcol], gemm_Bs[k][bcol + 1u]);
    }
    barrier();
  }
}

uint gemm_row(uint row0, uint i) { return row0 + gl_SubgroupID * 8u + i; }
uint gemm_col(uint col0, uint j) { return col0 + 8u * gl_SubgroupInvocationID + j; }

#else
#define GEMM_THREADS 256
#define GEMM_RI 4u
#define GEMM_CJ 4u
shared float gemm_As[GEMM_TK][GEMM_TM + 1u];
shared float gemm_Bs[GEMM_TK][GEMM_TN];

void gemm_accumulate(uint row0, uint col0, uint k_begin, uint k_end, inout float acc[GEMM_RI][GEMM_CJ]) {
  const uint tid = gl_LocalInvocationID.x;
  const uint tx = tid % 16u, ty = tid / 16u;
  const uint ak = tid % GEMM_TK, bn = tid % GEMM_TN;
  for (uint k0 = k_begin; k0 < k_end; k0 += GEMM_TK) {
    for (uint l = 0u; l < 4u; ++l) {
      const uint am = tid / GEMM_TK + 16u * l;  // e = tid + 256 l: am = e / 16, ak = e % 16
      const uint gk = k0 + ak;
      gemm_As[ak][am] = gk < k_end ? load_a(row0 + am, gk) : 0.0;
      const uint bk = tid / GEMM_TN + 4u * l;   // bk = e / 64, bn = e % 64
      const uint gk2 = k0 + bk;
      gemm_Bs[bk][bn] = gk2 < k_end ? load_b(gk2, col0 + bn) : 0.0;
    }
    barrier();
    for (uint k = 0u; k < GEMM_TK; ++k) {
      float ar[4], br[4];
      for (uint i = 0u; i < 4u; ++i) ar[i] = gemm_As[k][ty + 16u * i];
      for (uint j = 0u; j < 4u; ++j) br[j] = gemm_Bs[k][tx + 16u * j];
      for (uint i = 0u; i < 4u; ++i)
        for (uint j = 0u; j < 4u; ++j) acc[i][j] += ar[i] * br[j];
    }
    barrier();
  }
}

uint gemm_row(uint row0, uint i) { return row0 + gl_LocalInvocationID.x / 16u + 16u * i; }
uint gemm_col(uint col0, uint j) { return col0 + gl_LocalInvocationID.x % 16u + 16u * j; }
#endif

void gemm_zero(out float acc[GEMM_RI][GEMM_CJ]) {
  for (uint i = 0u; i < GEMM_RI; ++i)
    for (uint j = 0u; j < GEMM_CJ; ++j) acc[i][j] = 0.0;
}

#endif
