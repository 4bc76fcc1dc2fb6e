#version 450
#extension GL_GOOGLE_include_directive : require
// Backward of assemble.comp, step 2 of 3 (derivation in assemble_bwd_project.comp), as
// partial sums over chunks of vertices: invocation (o, c) streams chunk c's vertices in
// order for output o and writes one partial; sum_rows then adds the chunks in order, so the
// result is deterministic.
//   o <  B*N:        o = b*N + n          -> part_beta[c][o] = sum_{v in c} B_id[n,v] . gS[b,v]
//   o >= B*N:        o - B*N = (b*K + k)*M + m -> part_G[c][..] = sum_{v in c} W[k,v] e[b,m,v]
// (One workgroup per output with a shared-memory tree was 4x slower on lavapipe: the
// per-output rows were each read by 256 invocations in strides, the trees cost barriers.)
// Dispatch: x = ceil(B*(N + K*M) / 64), y = chunks.
layout(local_size_x = 64) in;
layout(std430, binding = 0) readonly buffer Bid { float bid[]; };    // [N,V,3]
layout(std430, binding = 1) readonly buffer Mask { float mask[]; };  // [K,V]
layout(std430, binding = 2) readonly buffer GS { float gS[]; };      // [B,V,3]
layout(std430, binding = 3) readonly buffer E { float e[]; };        // [B,M,V]
layout(std430, binding = 4) writeonly buffer PB { float part_beta[]; };  // [chunks, B*N]
layout(std430, binding = 5) writeonly buffer PG { float part_G[]; };     // [chunks, B*K*M]
// AssemblePush (assemble.glsl) plus the chunk length in vertices.
layout(push_constant) uniform Chunks { uint B, V, N, M, K, chunk; } q;
void main() {
  const uint o = gl_GlobalInvocationID.x, c = gl_WorkGroupID.y;
  const uint BN = q.B * q.N, BKM = q.B * q.K * q.M;
  if (o >= BN + BKM) return;
  const uint v0 = c * q.chunk, v1 = min(v0 + q.chunk, q.V);
  float acc = 0.0;
  if (o < BN) {
    const uint b = o / q.N, n = o % q.N, VV = q.V * 3u;
    for (uint i = 3u * v0; i < 3u * v1; ++i) acc += bid[n * VV + i] * gS[b * VV + i];
    part_beta[c * BN + o] = acc;
  } else {
    const uint g = o - BN;
    const uint m = g % q.M, bk = g / q.M, k = bk % q.K, b = bk / q.K;
    for (uint v = v0; v < v1; ++v) acc += mask[k * q.V + v] * e[(b * q.M + m) * q.V + v];
    part_G[c * BKM + g] = acc;
  }
}
