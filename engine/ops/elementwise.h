#pragma once
// Elementwise kernels: axpy, iota, a shader copy. Each records into a Recorder.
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

}  // namespace auface::ops
