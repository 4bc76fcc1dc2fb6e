#pragma once
// Dense linear-algebra kernels the rest of auface builds on (and the benchmark harness
// measures): axpy, shader copy, deterministic sum, SGEMM. Each records into a Recorder.
#include "tensor.h"
#include "vk/recorder.h"

namespace auface::ops {

// y += alpha * x (f32, same element count). Uses the vec4 kernel when the count is a
// multiple of 4 and both tensors are 16-byte aligned, the scalar one otherwise.
void axpy(vk::Recorder& rec, float alpha, const Tensor& x, const Tensor& y);

// out[i] = start + i (u32).
void iota(vk::Recorder& rec, const Tensor& out, uint32_t start = 0);

// dst = src with a shader (f32, element count a multiple of 4). For plain copies prefer
// Recorder::copy (a transfer command); this one exists to measure shader bandwidth.
void copy_vec4(vk::Recorder& rec, const Tensor& src, const Tensor& dst);

// out[0] = sum of x (f32), in a fixed order independent of the device and of scheduling
// (see shaders/reduce_sum.comp). `scratch` needs sum_scratch_elements(x.numel()) floats.
int64_t sum_scratch_elements(int64_t n);
void sum(vk::Recorder& rec, const Tensor& x, const Tensor& out, const Tensor& scratch);

// The grid of the first pass of sum(), for tests that replay the exact order on the CPU:
// `vec4` says which kernel runs (reduce_sum_vec4 when the count is a multiple of 4 and the
// tensor 16-byte aligned), `chunk` is per group in the kernel's unit (vec4s or floats).
struct SumPlan {
  bool vec4;
  uint32_t groups;
  uint32_t chunk;
};
SumPlan sum_plan(int64_t n, bool vec4);
SumPlan sum_plan(const Tensor& x);

// C = alpha * A B + beta * C for row-major f32 matrices A [M, K], B [K, N], C [M, N].
void gemm(vk::Recorder& rec, const Tensor& A, const Tensor& B, const Tensor& C, float alpha = 1.0f, float beta = 0.0f);

// out[j] = sum over r < rows, ascending, of x[r * n + j] with n = out.numel(): the column
// sums of x viewed as [rows, n] (shaders/sum_rows.comp). Deterministic.
void sum_rows(vk::Recorder& rec, const Tensor& x, int64_t rows, const Tensor& out, const std::string& label);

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
