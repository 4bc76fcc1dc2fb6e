#pragma once
// The fully connected layer, and the mean squared error loss on its output.
// The conventions every layer follows: nn/layers.h.
#include <cstdint>
#include <string>
#include <vector>

#include "tensor.h"
#include "vk/recorder.h"

namespace auface::nn {

// y [B,out] = x [B,in] w[out,in]^T + b[out] (b may be undefined).
void linear_forward(vk::Recorder& rec, const Tensor& x, const Tensor& w, const Tensor& b, const Tensor& y);
// y += x w^T (a second input of the same layer).
void linear_accumulate(vk::Recorder& rec, const Tensor& x, const Tensor& w, const Tensor& y);
// dx (may be undefined: not computed), dw, db (may be undefined) from dy [B,out].
void linear_backward(vk::Recorder& rec, const Tensor& x, const Tensor& w, const Tensor& dy, const Tensor& dx,
                     const Tensor& dw, const Tensor& db);

// loss[0] = lambda / n sum (y - t)^2, g = its gradient (overwritten). n up to a few 10^4.
void mse_loss(vk::Recorder& rec, const Tensor& y, const Tensor& t, float lambda, const Tensor& g, const Tensor& loss);

namespace ref {
using Vec = std::vector<double>;
Vec linear_forward(int64_t B, int64_t in, int64_t out, const Vec& x, const Vec& w, const Vec& b);
void linear_backward(int64_t B, int64_t in, int64_t out, const Vec& x, const Vec& w, const Vec& dy, Vec& dx, Vec& dw,
                     Vec& db);
}  // namespace ref

}  // namespace auface::nn
