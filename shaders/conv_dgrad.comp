#version 450
// auface-variant: cpu
#extension GL_GOOGLE_include_directive : require
// Input gradient of conv_fwd as an implicit GEMM, split into S x S sub-pixel phases so that
// no work is spent on taps that cannot reach a pixel (with stride 2, three quarters of them).
// For phase (ph, pw) the pixels are ih = ph + S i, iw = pw + S j, and the taps that reach
// them are kh = kh0 + S th with kh0 = (ph + P) mod S (likewise w). Per phase, with the batch
// folded into the columns:
//   dX[Cin, (n, i, j)] = Wt[Cin, (co, th, tw)] dcol[(co, th, tw), (n, i, j)],
//   Wt[ci, (co, th, tw)] = w[co, ci, kh, kw],  dcol = dy[n, co, i + m_h - th, j + m_w - tw]
// (0 outside), m = (ph + P) div S. Overwrites dx (a phase without taps writes zeros).
// Fixed-order sums: deterministic.
// Dispatch: x = ceil(n_per_z ceil(H/S) ceil(W/S) / 64), y = ceil(Cin / 64), z = slices S^2.
layout(std430, binding = 0) readonly buffer DY { float dy[]; };
layout(std430, binding = 1) readonly buffer Wt { float w[]; };
layout(std430, binding = 2) writeonly buffer DX { float dx[]; };
#include "common.glsl"
#include "conv_params.glsl"

uint kh0, kw0, ntw, taps;  // this workgroup's phase: first taps, taps along w, taps per channel
float inv_taps, inv_ntw;
int mh, mw;
uint dybase;
int col_i, col_j;  // this invocation's pixel within the phase
bool col_ok;

float load_a(uint row, uint k) {  // row = ci, k = (co, th, tw)
  if (row >= p.Cin) return 0.0;
  const uint co = fdiv(k, inv_taps), r = k - co * taps;
  if (p.S == 1u) return w[(co * p.Cin + row) * p.KK + r];  // one phase: the taps are (kh, kw)
  const uint th = fdiv(r, inv_ntw), tw = r - th * ntw;
  return w[((co * p.Cin + row) * p.KH + kh0 + p.S * th) * p.KW + kw0 + p.S * tw];
}
float load_b(uint k, uint col) {
  if (!col_ok) return 0.0;
  const uint co = fdiv(k, inv_taps), r = k - co * taps;
  const uint th = fdiv(r, inv_ntw), tw = r - th * ntw;
  const int oh = col_i + mh - int(th), ow = col_j + mw - int(tw);
  if (oh < 0 || ow < 0 || oh >= int(p.OH) || ow >= int(p.OW)) return 0.0;
  return dy[dybase + co * p.OH * p.OW + uint(oh) * p.OW + uint(ow)];
}
#include "gemm_core.glsl"
layout(local_size_x = GEMM_THREADS) in;

void main() {
  const uint phases = p.S * p.S;
  const uint phase = gl_WorkGroupID.z % phases, slice = gl_WorkGroupID.z / phases;
  const uint ph = phase / p.S, pw = phase % p.S;
  if (ph >= p.H || pw >= p.W) return;  // uniform: no pixels in this phase
  const uint Hp = (p.H - ph + p.S - 1u) / p.S, Wp = (p.W - pw + p.S - 1u) / p.S;
  kh0 = (ph + p.PAD) % p.S;
  kw0 = (pw + p.PAD) % p.S;
  const uint nth = kh0 < p.KH ? (p.KH - kh0 + p.S - 1u) / p.S : 0u;
  ntw = kw0 < p.KW ? (p.KW - kw0 + p.S - 1u) / p.S : 0u;
  taps = nth * ntw;
  inv_taps = taps > 0u ? 1.0 / float(taps) : 0.0;
  inv_ntw = ntw > 0u ? 1.0 / float(ntw) : 0.0;
  mh = int((ph + p.PAD) / p.S);
  mw = int((pw + p.PAD) / p.S);
  const uint n0 = slice * p.n_per_z, n1 = min(n0 + p.n_per_z, p.N);
  const uint per = Hp * Wp, cols = (n1 - n0) * per;
  const uint row0 = gl_WorkGroupID.y * GEMM_TM, col0 = gl_WorkGroupID.x * GEMM_TN;
  if (col0 >= cols) return;  // uniform: this phase has fewer pixels than the grid
  const float inv_per = 1.0 / float(per), inv_wp = 1.0 / float(Wp);
  const uint col = col0 + gl_LocalInvocationID.x % GEMM_TN;
  col_ok = col < cols;
  const uint n = n0 + fdiv(col, inv_per), q = col - (n - n0) * per;
  const uint i = fdiv(q, inv_wp);
  col_i = int(i);
  col_j = int(q - i * Wp);
  dybase = n * p.Cout * p.OH * p.OW;
  float acc[GEMM_RI][GEMM_CJ];
  gemm_zero(acc);
  gemm_accumulate(row0, col0, 0u, p.Cout * taps, acc);
  const uint HW = p.H * p.W;
  for (uint jj = 0u; jj < GEMM_CJ; ++jj) {
    const uint c = gemm_col(col0, jj);
    if (c >= cols) continue;
    const uint cn = n0 + fdiv(c, inv_per), cq = c - (cn - n0) * per;
    const uint ci_ = fdiv(cq, inv_wp), cj = cq - ci_ * Wp;
    const uint pix = (ph + p.S * ci_) * p.W + pw + p.S * cj;
    for (uint ii = 0u; ii < GEMM_RI; ++ii) {
      const uint r = gemm_row(row0, ii);
      if (r < p.Cin) dx[(cn * p.Cin + r) * HW + pix] = acc[ii][jj];
    }
  }
}
