#pragma once
// Convolution without bias: forward, backward to the input and to the weights (OIHW).
// The conventions every layer follows: nn/layers.h.
#include <cstdint>
#include <string>
#include <vector>

#include "tensor.h"
#include "vk/recorder.h"

namespace auface::nn {

struct ConvShape {
  int64_t N = 1, Cin = 1, H = 1, W = 1, Cout = 1, KH = 1, KW = 1, S = 1, P = 0;
  int64_t OH() const { return (H + 2 * P - KH) / S + 1; }
  int64_t OW() const { return (W + 2 * P - KW) / S + 1; }
  Shape x_shape() const { return {N, Cin, H, W}; }
  Shape w_shape() const { return {Cout, Cin, KH, KW}; }
  Shape y_shape() const { return {N, Cout, OH(), OW()}; }
  double flops() const { return 2.0 * double(N * Cout * OH() * OW()) * double(Cin * KH * KW); }
  std::string describe() const;  // "N8 64x56x56 -> 64 k3 s1 p1"
};
// Throws InputError when the shape is degenerate or beyond the kernels' index range.
void check_conv(const ConvShape& s);

// y = conv(x, w): x [N,Cin,H,W], w [Cout,Cin,KH,KW], y [N,Cout,OH,OW]; no bias.
void conv_forward(vk::Recorder& rec, const ConvShape& s, const Tensor& x, const Tensor& w, const Tensor& y);
// dx from dy [N,Cout,OH,OW] and w.
void conv_backward_input(vk::Recorder& rec, const ConvShape& s, const Tensor& dy, const Tensor& w, const Tensor& dx);
// dw from dy and x. Split over images for parallelism, the splits summed in fixed order:
// scratch from make_conv_wgrad_scratch(s); ResNet's memory plan sizes its arena slot with
// conv_wgrad_scratch_elements (0: none needed, pass any tensor).
int64_t conv_wgrad_splits(const ConvShape& s);
int64_t conv_wgrad_scratch_elements(const ConvShape& s);
Tensor make_conv_wgrad_scratch(vk::Context& ctx, const ConvShape& s);
void conv_backward_weight(vk::Recorder& rec, const ConvShape& s, const Tensor& dy, const Tensor& x, const Tensor& dw,
                          const Tensor& scratch);

namespace ref {
using Vec = std::vector<double>;
Vec conv_forward(const ConvShape& s, const Vec& x, const Vec& w);
void conv_backward(const ConvShape& s, const Vec& x, const Vec& w, const Vec& dy, Vec& dx, Vec& dw);
}  // namespace ref

}  // namespace auface::nn
