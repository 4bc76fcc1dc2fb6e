#pragma once
// CNN layers on Vulkan: convolution, batch/group normalisation (+ fused relu), relu and
// residual add, max and global-average pooling, linear, and a regression loss. Activations
// are NCHW f32, convolution weights OIHW (PyTorch's layouts, so torchvision weights load
// as they are). Each op records into a Recorder; every backward op OVERWRITES the
// gradients it produces (callers add contributions with accumulate()). All sums run in a
// fixed order: two runs give bit-identical results. ref:: holds double-precision CPU
// references of every op, used by the tests.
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

// Batch norm (statistics over N, H, W per channel) or group norm (over C/G channels and H, W
// per image and group); per-channel affine gamma, beta; optional relu after it.
enum class NormKind { Batch, Group };
// "batch" / "group", as configs, checkpoints and --norm spell them; norm_kind throws
// InputError for any other name.
const char* norm_name(NormKind k);
NormKind norm_kind(const std::string& name);
struct NormShape {
  int64_t N = 1, C = 1, H = 1, W = 1;
  NormKind kind = NormKind::Batch;
  int64_t groups = 32;  // group norm only; must divide C
  float eps = 1e-5f;
  float momentum = 0.1f;  // batch norm running statistics (PyTorch's convention)
  int64_t units() const { return kind == NormKind::Batch ? C : N * groups; }
  Shape x_shape() const { return {N, C, H, W}; }
};
void check_norm(const NormShape& s);
// training: batch statistics (batch norm then updates running_mean/var unless
// update_running is false: see norm_update_running); otherwise batch norm uses the running
// statistics. Group norm always uses the batch's (running_* unused: pass any tensor).
// mean, invstd f32[units] are written for backward.
// One layer's tensors as forward and backward share them: x [N,C,H,W], gamma and beta [C],
// and the per-unit statistics mean, invstd that a forward writes and the backward reads.
struct NormTensors {
  const Tensor& x;
  const Tensor& gamma;
  const Tensor& beta;
  const Tensor& mean;
  const Tensor& invstd;
};
struct NormMode {
  bool training = false;
  bool relu = false;           // y = max(norm(x), 0)
  bool update_running = true;  // forward only
};
void norm_forward(vk::Recorder& rec, const NormShape& s, const NormTensors& t, const Tensor& running_mean,
                  const Tensor& running_var, const Tensor& y, const NormMode& mode);
// Batch norm's running statistics from a training forward's saved mean/invstd, applied only
// when gate (an AdamW state, nn/optim.h) says the step's gradient was finite.
void norm_update_running(vk::Recorder& rec, const NormShape& s, const Tensor& mean, const Tensor& invstd,
                         const Tensor& running_mean, const Tensor& running_var, const Tensor& gate);
// sums f32[2 * units] scratch. dx, dgamma, dbeta overwritten.
void norm_backward(vk::Recorder& rec, const NormShape& s, const NormTensors& t, const Tensor& dy, const Tensor& sums,
                   const Tensor& dx, const Tensor& dgamma, const Tensor& dbeta, const NormMode& mode);

// Elementwise (same element counts): y = max(x, 0); y = max(a + b, 0); y = a + b;
// dx = y > 0 ? dy : 0; y += x.
void relu(vk::Recorder& rec, const Tensor& x, const Tensor& y);
void add_relu(vk::Recorder& rec, const Tensor& a, const Tensor& b, const Tensor& y);
void add(vk::Recorder& rec, const Tensor& a, const Tensor& b, const Tensor& y);
void relu_backward(vk::Recorder& rec, const Tensor& dy, const Tensor& y, const Tensor& dx);
void accumulate(vk::Recorder& rec, const Tensor& x, const Tensor& y);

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
Vec conv_forward(const ConvShape& s, const Vec& x, const Vec& w);
void conv_backward(const ConvShape& s, const Vec& x, const Vec& w, const Vec& dy, Vec& dx, Vec& dw);
struct NormOut {
  Vec y, mean, invstd, running_mean, running_var;
};
// running_* are the inputs' values, updated when training batch norm.
NormOut norm_forward(const NormShape& s, const Vec& x, const Vec& gamma, const Vec& beta, Vec running_mean,
                     Vec running_var, bool training, bool relu);
void norm_backward(const NormShape& s, const Vec& x, const Vec& dy, const Vec& gamma, const Vec& beta, const Vec& mean,
                   const Vec& invstd, bool training, bool relu, Vec& dx, Vec& dgamma, Vec& dbeta);
Vec maxpool_forward(const PoolShape& s, const Vec& x, std::vector<int32_t>& arg);
Vec maxpool_backward(const PoolShape& s, const Vec& dy, const std::vector<int32_t>& arg);
Vec avgpool_forward(int64_t planes, int64_t hw, const Vec& x);
Vec linear_forward(int64_t B, int64_t in, int64_t out, const Vec& x, const Vec& w, const Vec& b);
void linear_backward(int64_t B, int64_t in, int64_t out, const Vec& x, const Vec& w, const Vec& dy, Vec& dx, Vec& dw,
                     Vec& db);
}  // namespace ref

}  // namespace auface::nn
