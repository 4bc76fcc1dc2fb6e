#version 450
#extension GL_GOOGLE_include_directive : require
// loss = lambda / n sum_i (y_i - t_i)^2 over n values; grad = 2 lambda / n (y - t)
// (overwritten). One workgroup, fixed-order tree: deterministic. For regression targets
// (small n); the reconstruction losses live in losses.h.
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer Y { float y[]; };
layout(std430, binding = 1) readonly buffer T { float t[]; };
layout(std430, binding = 2) writeonly buffer G { float g[]; };
layout(std430, binding = 3) writeonly buffer L { float loss[]; };
layout(push_constant) uniform P { uint n; float lambda; } p;
shared float red[256];
void main() {
  const uint tid = gl_LocalInvocationID.x;
  const float k = p.lambda / float(p.n);
  float s = 0.0;
  for (uint i = tid; i < p.n; i += 256u) {
    const float d = y[i] - t[i];
    s += d * d;
    g[i] = 2.0 * k * d;
  }
  red[tid] = s;
  barrier();
  for (uint w = 128u; w > 0u; w >>= 1u) {
    if (tid < w) red[tid] += red[tid + w];
    barrier();
  }
  if (tid == 0u) loss[0] = k * red[0];
}
