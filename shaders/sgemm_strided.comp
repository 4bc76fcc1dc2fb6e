#version 450
// auface-variant: cpu
#extension GL_GOOGLE_include_directive : require
// Batched strided GEMM: for each batch z,
//   C[z](m, n) = alpha sum_k A[z](m, k) B[z](k, n) + beta C[z](m, n) + bias[n] (if has_bias)
// with element (m, k) of A at a[z sa_z + m sa_m + k sa_k] (likewise B, C). Any transpose is a
// choice of strides: the linear layer's forward and both backward products use it.
// Dispatch: x = ceil(N / 64), y = ceil(M / 64), z = batches.
layout(std430, binding = 0) readonly buffer A { float a[]; };
layout(std430, binding = 1) readonly buffer B { float b[]; };
layout(std430, binding = 2) buffer C { float c[]; };
layout(std430, binding = 3) readonly buffer Bias { float bias[]; };
layout(push_constant) uniform P {
  uint M, N, K;
  uint sa_m, sa_k, sb_k, sb_n, sc_m, sc_n;
  uint sa_z, sb_z, sc_z;
  float alpha, beta;
  uint has_bias;
} p;

uint za, zb;
float load_a(uint row, uint k) { return row < p.M ? a[za + row * p.sa_m + k * p.sa_k] : 0.0; }
float load_b(uint k, uint col) { return col < p.N ? b[zb + k * p.sb_k + col * p.sb_n] : 0.0; }
#include "gemm_core.glsl"
layout(local_size_x = GEMM_THREADS) in;

void main() {
  const uint z = gl_WorkGroupID.z;
  za = z * p.sa_z;
  zb = z * p.sb_z;
  const uint row0 = gl_WorkGroupID.y * GEMM_TM, col0 = gl_WorkGroupID.x * GEMM_TN;
  float acc[GEMM_RI][GEMM_CJ];
  gemm_zero(acc);
  gemm_accumulate(row0, col0, 0u, p.K, acc);
  for (uint i = 0u; i < GEMM_RI; ++i) {
    const uint r = gemm_row(row0, i);
    if (r >= p.M) continue;
    for (uint j = 0u; j < GEMM_CJ; ++j) {
      const uint col = gemm_col(col0, j);
      if (col >= p.N) continue;
      const uint idx = z * p.sc_z + r * p.sc_m + col * p.sc_n;
      float v = p.alpha * acc[i][j];
      if (p.beta != 0.0) v += p.beta * c[idx];
      if (p.has_bias != 0u) v += bias[col];
      c[idx] = v;
    }
  }
}
