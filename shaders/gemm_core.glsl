// Tiled GEMM core shared by sgemm_strided, conv_fwd, conv_dgrad and conv_wgrad.
// A workgroup of 256 invocations computes a 64 x 64 tile of C = A B; each invocation holds a
// 4 x 4 register block (rows ty + 16 i, columns tx + 16 j). 16-deep slices of A and B are
// staged in shared memory. The includer defines, before including this file:
//   float load_a(uint row, uint k);   // A[row, k], 0 outside the matrix
//   float load_b(uint k, uint col);   // B[k, col], 0 outside the matrix
// Staging is laid out so that each invocation always loads the same B column
// (col0 + tid % 64) and the same A depth offset (tid % 16): includers that decode a column
// (a pixel) or a depth index expensively may precompute it once per invocation.
// Index decoding uses fdiv() from common.glsl (include it first).
#ifndef AUFACE_GEMM_CORE_GLSL
#define AUFACE_GEMM_CORE_GLSL

const uint GEMM_TM = 64u, GEMM_TN = 64u, GEMM_TK = 16u;
shared float gemm_As[GEMM_TK][GEMM_TM + 1u];
shared float gemm_Bs[GEMM_TK][GEMM_TN];

// acc += A[row0 .. +64, k_begin .. k_end) B[k_begin .. k_end, col0 .. +64), depth in
// fixed ascending order (deterministic).
void gemm_accumulate(uint row0, uint col0, uint k_begin, uint k_end, inout float acc[4][4]) {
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

void gemm_zero(out float acc[4][4]) {
  for (uint i = 0u; i < 4u; ++i)
    for (uint j = 0u; j < 4u; ++j) acc[i][j] = 0.0;
}

uint gemm_row(uint row0, uint i) { return row0 + gl_LocalInvocationID.x / 16u + 16u * i; }
uint gemm_col(uint col0, uint j) { return col0 + gl_LocalInvocationID.x % 16u + 16u * j; }

#endif
