#version 450
#extension GL_GOOGLE_include_directive : require
// Input gradient of conv_fwd as an implicit GEMM, the batch folded into the columns:
//   dX[Cin, (n, ih, iw)] = Wt[Cin, Cout*KH*KW] dcol[Cout*KH*KW, (n, ih, iw)], with
//   Wt[ci, (co, kh, kw)] = w[co, ci, kh, kw] and
//   dcol[(co, kh, kw), (n, ih, iw)] = dy[n, co, oh, ow] where ih = oh*S - P + kh (likewise w),
//   0 where no such (oh, ow) exists. Overwrites dx. Fixed-order sums: deterministic.
// Dispatch: x = ceil(n_per_z * H*W / 64), y = ceil(Cin / 64), z = image slices.
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer DY { float dy[]; };
layout(std430, binding = 1) readonly buffer Wt { float w[]; };
layout(std430, binding = 2) writeonly buffer DX { float dx[]; };
#include "common.glsl"
#include "conv_params.glsl"

uint dybase;
int col_ih, col_iw;  // this invocation's input pixel
bool col_ok;

float load_a(uint row, uint k) {  // row = ci, k = (co, kh, kw)
  if (row >= p.Cin) return 0.0;
  const uint co = fdiv(k, p.inv_kk), r = k - co * p.KK;
  return w[(co * p.Cin + row) * p.KK + r];
}
float load_b(uint k, uint col) {
  if (!col_ok) return 0.0;
  const uint co = fdiv(k, p.inv_kk), r = k - co * p.KK;
  const uint kh = fdiv(r, p.inv_kw), kw = r - kh * p.KW;
  const int th = col_ih + int(p.PAD) - int(kh), tw = col_iw + int(p.PAD) - int(kw);
  if (th < 0 || tw < 0) return 0.0;
  const uint oh = uint(th) / p.S, ow = uint(tw) / p.S;  // S is 1 or 2 in practice
  if (oh * p.S != uint(th) || ow * p.S != uint(tw) || oh >= p.OH || ow >= p.OW) return 0.0;
  return dy[dybase + co * p.OH * p.OW + oh * p.OW + ow];
}
#include "gemm_core.glsl"

void main() {
  const uint HW = p.H * p.W;
  const uint n0 = gl_WorkGroupID.z * p.n_per_z, n1 = min(n0 + p.n_per_z, p.N);
  const uint cols = (n1 - n0) * HW;
  const uint row0 = gl_WorkGroupID.y * GEMM_TM, col0 = gl_WorkGroupID.x * GEMM_TN;
  const uint col = col0 + gl_LocalInvocationID.x % GEMM_TN;
  col_ok = col < cols;
  const uint n = n0 + fdiv(col, p.inv_hw), q = col - (n - n0) * HW;
  const uint ih = fdiv(q, p.inv_w);
  col_ih = int(ih);
  col_iw = int(q - ih * p.W);
  dybase = n * p.Cout * p.OH * p.OW;
  float acc[4][4];
  gemm_zero(acc);
  gemm_accumulate(row0, col0, 0u, p.Cout * p.KK, acc);
  for (uint j = 0u; j < 4u; ++j) {
    const uint c = gemm_col(col0, j);
    if (c >= cols) continue;
    const uint cn = n0 + fdiv(c, p.inv_hw), cq = c - (cn - n0) * HW;
    for (uint i = 0u; i < 4u; ++i) {
      const uint r = gemm_row(row0, i);
      if (r < p.Cin) dx[(cn * p.Cin + r) * HW + cq] = acc[i][j];
    }
  }
}
