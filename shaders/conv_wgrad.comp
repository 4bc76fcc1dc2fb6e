#version 450
// auface-variant: cpu
#extension GL_GOOGLE_include_directive : require
// Weight gradient of conv_fwd as an implicit GEMM whose depth runs over (image, output pixel):
//   dW[Cout, Cin*KH*KW] = sum_{(n, q)} dy[n, :, q] col[:, (n, q)]^T.
// Split-K for parallelism: split z sums images [z n_per_z, (z + 1) n_per_z) into partial[z]
// (the host then sums the splits in fixed order with sum_rows): deterministic.
// Dispatch: x = ceil(CKK / 64), y = ceil(Cout / 64), z = splits.
layout(std430, binding = 0) readonly buffer DY { float dy[]; };
layout(std430, binding = 1) readonly buffer X { float x[]; };
layout(std430, binding = 2) writeonly buffer DW { float dw[]; };
#include "common.glsl"
#include "conv_params.glsl"

uint n0;
uint col_ci;  // this invocation's B column (ci, kh, kw)
int col_kh, col_kw;
bool col_ok;

float load_a(uint row, uint k) {  // row = co, k = (image, output pixel) of this split
  if (row >= p.Cout) return 0.0;
  const uint P = p.OH * p.OW;
  const uint n = fdiv(k, p.inv_p), q = k - n * P;
  return dy[((n0 + n) * p.Cout + row) * P + q];
}
float load_b(uint k, uint col) {  // B[k = (image, pixel), col = (ci, kh, kw)]
  if (!col_ok) return 0.0;
  const uint P = p.OH * p.OW;
  const uint n = fdiv(k, p.inv_p), q = k - n * P;
  const uint oh = fdiv(q, p.inv_ow), ow = q - oh * p.OW;
  const int ih = int(oh * p.S) - int(p.PAD) + col_kh, iw = int(ow * p.S) - int(p.PAD) + col_kw;
  if (ih < 0 || iw < 0 || ih >= int(p.H) || iw >= int(p.W)) return 0.0;
  return x[(((n0 + n) * p.Cin + col_ci) * p.H + uint(ih)) * p.W + uint(iw)];
}
#include "gemm_core.glsl"
layout(local_size_x = GEMM_THREADS) in;

void main() {
  const uint split = gl_WorkGroupID.z;
  const uint row0 = gl_WorkGroupID.y * GEMM_TM, col0 = gl_WorkGroupID.x * GEMM_TN;
  const uint col = col0 + gl_LocalInvocationID.x % GEMM_TN;
  col_ok = col < p.CKK;
  col_ci = fdiv(col, p.inv_kk);
  const uint r = col - col_ci * p.KK;
  const uint kh = fdiv(r, p.inv_kw);
  col_kh = int(kh);
  col_kw = int(r - kh * p.KW);
  n0 = split * p.n_per_z;
  const uint n1 = min(n0 + p.n_per_z, p.N);
  float acc[GEMM_RI][GEMM_CJ];
  gemm_zero(acc);
  gemm_accumulate(row0, col0, 0u, (n1 - n0) * p.OH * p.OW, acc);
  for (uint i = 0u; i < GEMM_RI; ++i) {
    const uint rr = gemm_row(row0, i);
    if (rr >= p.Cout) continue;
    for (uint j = 0u; j < GEMM_CJ; ++j) {
      const uint c = gemm_col(col0, j);
      if (c < p.CKK) dw[(split * p.Cout + rr) * p.CKK + c] = acc[i][j];
    }
  }
}
