#version 450
#extension GL_GOOGLE_include_directive : require
// Max pooling K x K, stride S, padding PAD (padding never wins, as in PyTorch). Writes the
// maximum and the flat in-plane index of the first maximum in scan order (for backward).
// NaN propagates: a NaN in the window wins. Dispatch: x = ceil(OH*OW / 256), y = planes.
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 1) writeonly buffer Y { float y[]; };
layout(std430, binding = 2) writeonly buffer Arg { int arg[]; };
#include "pool_params.glsl"
void main() {
  const uint q = gl_WorkGroupID.x * 256u + gl_LocalInvocationID.x, plane = gl_WorkGroupID.y;
  if (q >= p.OH * p.OW) return;
  const uint oh = q / p.OW, ow = q % p.OW;
  const int h0 = int(oh * p.S) - int(p.PAD), w0 = int(ow * p.S) - int(p.PAD);
  float best = 0.0;
  int at = -1;
  for (uint kh = 0u; kh < p.K; ++kh) {
    const int ih = h0 + int(kh);
    if (ih < 0 || ih >= int(p.H)) continue;
    for (uint kw = 0u; kw < p.K; ++kw) {
      const int iw = w0 + int(kw);
      if (iw < 0 || iw >= int(p.W)) continue;
      const int idx = ih * int(p.W) + iw;
      const float v = x[plane * p.H * p.W + uint(idx)];
      if (at < 0 || v > best || (isnan(v) && !isnan(best))) {
        best = v;
        at = idx;
      }
    }
  }
  y[plane * p.OH * p.OW + q] = best;
  arg[plane * p.OH * p.OW + q] = at;
}
