#pragma once
// Deterministic reductions: the sum of a tensor and the column sums of a matrix.
#include <string>

#include "tensor.h"
#include "vk/recorder.h"

namespace auface::ops {

// out[0] = sum of x (f32), in a fixed order independent of the device and of scheduling
// (see shaders/reduce_sum.comp). scratch from make_sum_scratch(x.numel()); an op that sums
// inside its own scratch, or a memory plan, sizes that part with sum_scratch_elements.
int64_t sum_scratch_elements(int64_t n);
Tensor make_sum_scratch(vk::Context& ctx, int64_t n);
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

// out[j] = sum over r < rows, ascending, of x[r * n + j] with n = out.numel(): the column
// sums of x viewed as [rows, n] (shaders/sum_rows.comp). Deterministic.
void sum_rows(vk::Recorder& rec, const Tensor& x, int64_t rows, const Tensor& out, const std::string& label);

}  // namespace auface::ops
