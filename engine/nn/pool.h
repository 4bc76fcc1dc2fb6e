#pragma once
// Max pooling and global average pooling.
// The conventions every layer follows: nn/layers.h.
#include <cstdint>
#include <string>
#include <vector>

#include "tensor.h"
#include "vk/recorder.h"

namespace auface::nn {

struct PoolShape {
  int64_t N = 1, C = 1, H = 1, W = 1, K = 3, S = 2, P = 1;
  int64_t OH() const { return (H + 2 * P - K) / S + 1; }
  int64_t OW() const { return (W + 2 * P - K) / S + 1; }
  Shape y_shape() const { return {N, C, OH(), OW()}; }
};
// y [N,C,OH,OW] and arg i32 (index of the max in its input plane) for backward.
void maxpool_forward(vk::Recorder& rec, const PoolShape& s, const Tensor& x, const Tensor& y, const Tensor& arg);
void maxpool_backward(vk::Recorder& rec, const PoolShape& s, const Tensor& dy, const Tensor& arg, const Tensor& dx);
// x [N,C,H,W] -> y [N,C]; and dx = dy / (H W) broadcast.
void avgpool_forward(vk::Recorder& rec, const Tensor& x, const Tensor& y);
void avgpool_backward(vk::Recorder& rec, const Tensor& dy, const Tensor& dx);

namespace ref {
using Vec = std::vector<double>;
Vec maxpool_forward(const PoolShape& s, const Vec& x, std::vector<int32_t>& arg);
Vec maxpool_backward(const PoolShape& s, const Vec& dy, const std::vector<int32_t>& arg);
Vec avgpool_forward(int64_t planes, int64_t hw, const Vec& x);
}  // namespace ref

}  // namespace auface::nn
