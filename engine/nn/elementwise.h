#pragma once
// Elementwise layers: relu, residual add (with relu), accumulation.
// The conventions every layer follows: nn/layers.h.
#include <cstdint>
#include <string>
#include <vector>

#include "tensor.h"
#include "vk/recorder.h"

namespace auface::nn {

// Elementwise (same element counts): y = max(x, 0); y = max(a + b, 0); y = a + b;
// dx = y > 0 ? dy : 0; y += x.
void relu(vk::Recorder& rec, const Tensor& x, const Tensor& y);
void add_relu(vk::Recorder& rec, const Tensor& a, const Tensor& b, const Tensor& y);
void add(vk::Recorder& rec, const Tensor& a, const Tensor& b, const Tensor& y);
void relu_backward(vk::Recorder& rec, const Tensor& dy, const Tensor& y, const Tensor& dx);
void accumulate(vk::Recorder& rec, const Tensor& x, const Tensor& y);

}  // namespace auface::nn
