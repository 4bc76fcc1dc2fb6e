#version 450
// auface-variant: cpu
#extension GL_GOOGLE_include_directive : require
// 2-D convolution (cross-correlation, no bias) as an implicit GEMM, NCHW activations, OIHW
// weights: Y[Cout, (n, oh, ow)] = W[Cout, Cin*KH*KW] col[Cin*KH*KW, (n, oh, ow)] with
//   col[(ci, kh, kw), (n, oh, ow)] = x[n, ci, oh*S - P + kh, ow*S - P + kw] (0 outside),
// the batch folded into the columns. The im2col matrix is never stored: B-tile loads gather
// from x. Dispatch: x = ceil(n_per_z * OH*OW / 64), y = ceil(Cout / 64), z = image slices.
layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 1) readonly buffer Wt { float w[]; };
layout(std430, binding = 2) writeonly buffer Y { float y[]; };
#include "common.glsl"
#include "conv_params.glsl"

uint n0, n1;           // this slice's images
uint xbase;            // this invocation's column: its image's input
int col_ih0, col_iw0;  // and its output pixel's top-left input tap
bool col_ok;

float load_a(uint row, uint k) { return row < p.Cout ? w[row * p.CKK + k] : 0.0; }
float load_b(uint k, uint col) {
  if (!col_ok) return 0.0;
  const uint ci = fdiv(k, p.inv_kk), r = k - ci * p.KK;
  const uint kh = fdiv(r, p.inv_kw), kw = r - kh * p.KW;
  const int ih = col_ih0 + int(kh), iw = col_iw0 + int(kw);
  if (ih < 0 || iw < 0 || ih >= int(p.H) || iw >= int(p.W)) return 0.0;
  return x[xbase + ci * p.H * p.W + uint(ih) * p.W + uint(iw)];
}
#include "gemm_core.glsl"
layout(local_size_x = GEMM_THREADS) in;

void main() {
  const uint P = p.OH * p.OW;
  n0 = gl_WorkGroupID.z * p.n_per_z;
  n1 = min(n0 + p.n_per_z, p.N);
  const uint cols = (n1 - n0) * P;
  const uint row0 = gl_WorkGroupID.y * GEMM_TM, col0 = gl_WorkGroupID.x * GEMM_TN;
  const uint col = col0 + gl_LocalInvocationID.x % GEMM_TN;
  col_ok = col < cols;
  const uint n = n0 + fdiv(col, p.inv_p), q = col - (n - n0) * P;
  const uint oh = fdiv(q, p.inv_ow), ow = q - oh * p.OW;
  xbase = n * p.Cin * p.H * p.W;
  col_ih0 = int(oh * p.S) - int(p.PAD);
  col_iw0 = int(ow * p.S) - int(p.PAD);
  float acc[GEMM_RI][GEMM_CJ];
  gemm_zero(acc);
  gemm_accumulate(row0, col0, 0u, p.CKK, acc);
  for (uint j = 0u; j < GEMM_CJ; ++j) {
    const uint c = gemm_col(col0, j);
    if (c >= cols) continue;
    const uint cn = n0 + fdiv(c, p.inv_p), cq = c - (cn - n0) * P;
    for (uint i = 0u; i < GEMM_RI; ++i) {
      const uint r = gemm_row(row0, i);
      if (r < p.Cout) y[(cn * p.Cout + r) * P + cq] = acc[i][j];
    }
  }
}
