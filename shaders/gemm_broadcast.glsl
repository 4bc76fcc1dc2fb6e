// The cpu builds' inner step (AUFACE_CPU_BUILD; shaders/gemm_core.glsl, sgemm.comp): an 8 x 8
// register block float ACC[8][8] += (the subgroup's 8 A values) x (this lane's 8 B values).
// Lane r of the 8-wide subgroup holds AV, row r's A value at this depth; subgroupBroadcast
// (a register shuffle on llvmpipe) hands it to every lane. B0, B1: this lane's 8 columns.
// A macro, not a function: subgroupBroadcast takes a constant lane, and the block stays in
// registers without an array copy.
#ifndef AUFACE_GEMM_BROADCAST_GLSL
#define AUFACE_GEMM_BROADCAST_GLSL
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_ballot : require

#define GEMM_BROADCAST_ROW(ACC, AV, B0, B1, R)                  \
  {                                                             \
    const float s_ = subgroupBroadcast(AV, R);                  \
    for (uint j_ = 0u; j_ < 4u; ++j_) ACC[R][j_] += s_ * B0[j_]; \
    for (uint j_ = 0u; j_ < 4u; ++j_) ACC[R][4u + j_] += s_ * B1[j_]; \
  }
#define GEMM_BROADCAST_FMA(ACC, AV, B0_EXPR, B1_EXPR)                                          \
  {                                                                                            \
    const vec4 b0_ = B0_EXPR, b1_ = B1_EXPR;                                                   \
    GEMM_BROADCAST_ROW(ACC, AV, b0_, b1_, 0u) GEMM_BROADCAST_ROW(ACC, AV, b0_, b1_, 1u)        \
    GEMM_BROADCAST_ROW(ACC, AV, b0_, b1_, 2u) GEMM_BROADCAST_ROW(ACC, AV, b0_, b1_, 3u)        \
    GEMM_BROADCAST_ROW(ACC, AV, b0_, b1_, 4u) GEMM_BROADCAST_ROW(ACC, AV, b0_, b1_, 5u)        \
    GEMM_BROADCAST_ROW(ACC, AV, b0_, b1_, 6u) GEMM_BROADCAST_ROW(ACC, AV, b0_, b1_, 7u)        \
  }

#endif
