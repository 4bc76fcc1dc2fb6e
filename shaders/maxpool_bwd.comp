#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of maxpool_fwd as a gather (no atomics, fixed order): each input pixel sums dy
// over the windows that contain it and chose it. Overwrites dx.
// Dispatch: x = ceil(H*W / 256), y = planes.
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer DY { float dy[]; };
layout(std430, binding = 1) readonly buffer Arg { int arg[]; };
layout(std430, binding = 2) writeonly buffer DX { float dx[]; };
#include "pool_params.glsl"
void main() {
  const uint i = gl_WorkGroupID.x * 256u + gl_LocalInvocationID.x, plane = gl_WorkGroupID.y;
  if (i >= p.H * p.W) return;
  const int ih = int(i / p.W), iw = int(i % p.W);
  // Windows oh with oh*S - PAD <= ih <= oh*S - PAD + K - 1.
  const int oh_lo = max((ih + int(p.PAD) - int(p.K) + int(p.S)) / int(p.S), 0);
  const int oh_hi = min((ih + int(p.PAD)) / int(p.S), int(p.OH) - 1);
  const int ow_lo = max((iw + int(p.PAD) - int(p.K) + int(p.S)) / int(p.S), 0);
  const int ow_hi = min((iw + int(p.PAD)) / int(p.S), int(p.OW) - 1);
  float s = 0.0;
  for (int oh = oh_lo; oh <= oh_hi; ++oh)
    for (int ow = ow_lo; ow <= ow_hi; ++ow) {
      const uint q = plane * p.OH * p.OW + uint(oh) * p.OW + uint(ow);
      if (arg[q] == int(i)) s += dy[q];
    }
  dx[plane * p.H * p.W + i] = s;
}
