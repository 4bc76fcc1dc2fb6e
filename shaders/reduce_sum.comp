#version 450
#extension GL_GOOGLE_include_directive : require
// Deterministic sum. Workgroup g adds x[g*chunk, min(n, (g+1)*chunk)) and writes out[g].
// The order of every addition is fixed by the indices alone (never by scheduling, atomics
// or the subgroup size), so the result is bit-identical run to run and on any device:
//   invocation t keeps 4 partial sums; element chunk_begin + (4*it + j)*256 + t goes to
//   sum j (it = 0, 1, ...); then s = (s0 + s1) + (s2 + s3);
//   then a shared-memory tree: for w = 128, 64, ..., 1: s[t] += s[t + w] for t < w.
// The host runs it twice for large inputs: n -> G partials -> 1 (ops/reduce.cpp), and the
// CPU reference in tests/ repeats exactly this order.
#include "common.glsl"
layout(local_size_x = 256) in;
layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 1) writeonly buffer O { float out_[]; };
layout(push_constant) uniform P { uint n; uint chunk; uint groups; } p;
shared float s[256];
void main() {
  const uint g = flat_group_id();
  if (g >= p.groups) return;  // whole group leaves together: no barrier is skipped by half a group
  const uint t = gl_LocalInvocationID.x;
  const uint begin = g * p.chunk;
  const uint end = min(p.n, begin + p.chunk);
  float a0 = 0.0, a1 = 0.0, a2 = 0.0, a3 = 0.0;
  const uint steps = (p.chunk + 1023u) / 1024u;  // uniform trip count keeps lavapipe's loop vectorised
  for (uint k = 0u; k < steps; ++k) {
    const uint i = begin + k * 1024u + t;
    if (i < end) a0 += x[i];
    if (i + 256u < end) a1 += x[i + 256u];
    if (i + 512u < end) a2 += x[i + 512u];
    if (i + 768u < end) a3 += x[i + 768u];
  }
  s[t] = (a0 + a1) + (a2 + a3);
  barrier();
  for (uint w = 128u; w > 0u; w >>= 1u) {
    if (t < w) s[t] += s[t + w];
    barrier();
  }
  if (t == 0u) out_[g] = s[0];
}
