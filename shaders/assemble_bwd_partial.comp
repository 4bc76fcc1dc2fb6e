#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of assemble.comp, step 2 of 3 (derivation in assemble_bwd_project.comp), as
// partial sums over chunks of vertex blocks: invocation (o, c) streams chunk c's blocks in
// order for output o and writes one partial; sum_rows then adds the chunks in order, so the
// result is deterministic.
//   o <  B*N:        o = b*N + n          -> part_beta[c][o] = sum_{v in c} B_id[n,v] . gS[b,v]
//   o >= B*N:        o - B*N = (b*K + k)*M + m -> part_G[c][..] = sum_{v in c} W[k,v] e[b,m,v]
// Everything is read as vec4 in the padded block layout (assemble.glsl; gSp and e from step
// 1, zeros past V). (One workgroup per output with a shared-memory tree was 4x slower on
// lavapipe: the per-output rows were each read by 256 invocations in strides, the trees
// cost barriers.) Dispatch: x = ceil(B*(N + K*M) / 64), y = chunks.
#define ASSEMBLE_OWN_PUSH
#include "assemble.glsl"
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Bid { vec4 bid[]; };    // [N,Vp,3]
layout(std430, binding = 1) readonly buffer Mask { vec4 mask[]; };  // [K,Vp]
layout(std430, binding = 2) readonly buffer GSp { vec4 gSp[]; };    // [B,Vp,3]
layout(std430, binding = 3) readonly buffer E { vec4 e[]; };        // [B,M,Vp]
layout(std430, binding = 4) writeonly buffer PB { float part_beta[]; };  // [chunks, B*N]
layout(std430, binding = 5) writeonly buffer PG { float part_G[]; };     // [chunks, B*K*M]
// AssemblePush (assemble.glsl) plus the chunk length in blocks of 4 vertices.
layout(push_constant) uniform Chunks { uint B, V, N, M, K, chunk; } q;
void main() {
  const uint o = gl_GlobalInvocationID.x, c = gl_WorkGroupID.y;
  const uint BN = q.B * q.N, BKM = q.B * q.K * q.M;
  if (o >= BN + BKM) return;
  const uint Vp = padded_vertices(q.V), Q = 3u * Vp / 4u;
  const uint i0 = c * q.chunk, i1 = min(i0 + q.chunk, Vp / 4u);
  float acc = 0.0;
  if (o < BN) {
    const uint b = o / q.N, n = o % q.N;
    for (uint i = 3u * i0; i < 3u * i1; ++i) acc += dot(bid[n * Q + i], gSp[b * Q + i]);
    part_beta[c * BN + o] = acc;
  } else {
    const uint g = o - BN;
    const uint m = g % q.M, bk = g / q.M, k = bk % q.K, b = bk / q.K;
    for (uint i = i0; i < i1; ++i) acc += dot(mask[k * (Vp / 4u) + i], e[(b * q.M + m) * (Vp / 4u) + i]);
    part_G[c * BKM + g] = acc;
  }
}
