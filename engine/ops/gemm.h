#pragma once
// Matrix products: SGEMM and the batched strided GEMM (the CNN layers and the benchmarks).
#include "tensor.h"
#include "vk/recorder.h"

namespace auface::ops {

// C = alpha * A B + beta * C for row-major f32 matrices A [M, K], B [K, N], C [M, N].
void gemm(vk::Recorder& rec, const Tensor& A, const Tensor& B, const Tensor& C, float alpha = 1.0f, float beta = 0.0f);

// Batched strided GEMM (shaders/sgemm_strided.comp): for z < batches,
//   C[z](m, n) = alpha sum_k A[z](m, k) B[z](k, n) + beta C[z](m, n) + bias[n]
// with element strides per operand (any transpose is a stride choice). Offsets and strides
// count f32 elements from the start of each tensor; bias may be undefined.
struct GemmStrides {
  int64_t M, N, K;
  int64_t a_m, a_k, b_k, b_n, c_m, c_n;
  int64_t a_z = 0, b_z = 0, c_z = 0, batches = 1;
};
void gemm_strided(vk::Recorder& rec, const GemmStrides& g, const Tensor& A, const Tensor& B, const Tensor& C,
                  const Tensor& bias = {}, float alpha = 1.0f, float beta = 0.0f);

}  // namespace auface::ops
