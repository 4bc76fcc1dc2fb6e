#pragma once
// Batch and group normalisation with a per-channel affine and an optional fused relu.
// The conventions every layer follows: nn/layers.h.
#include <cstdint>
#include <string>
#include <vector>

#include "tensor.h"
#include "vk/recorder.h"

namespace auface::nn {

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

namespace ref {
using Vec = std::vector<double>;
struct NormOut {
  Vec y, mean, invstd, running_mean, running_var;
};
// running_* are the inputs' values, updated when training batch norm.
NormOut norm_forward(const NormShape& s, const Vec& x, const Vec& gamma, const Vec& beta, Vec running_mean,
                     Vec running_var, bool training, bool relu);
void norm_backward(const NormShape& s, const Vec& x, const Vec& dy, const Vec& gamma, const Vec& beta, const Vec& mean,
                   const Vec& invstd, bool training, bool relu, Vec& dx, Vec& dgamma, Vec& dbeta);
}  // namespace ref

}  // namespace auface::nn
