#pragma once
// The regression head's output rho (paper Sec. 3.2) decoded into the tensors the rendering
// ops read. The network's last linear layer emits raw[B, R] (R = outputs()); column groups,
// each decoded as base + scale * raw (or base * exp(scale * raw) for the face scale):
//   pose  6      pitch, yaw, roll: raw radians;  s = s0 exp(raw);  tx, ty = centre + (size/4) raw
//   beta  N      identity coefficients (units of the model's sigma), scale 1
//   eta   K x M  personalised AU blendshape weights: template eta + 0.1 raw
//   alpha K      AU activations, scale 1, clamped to [AlphaBounds::lower, upper] (default
//                [0, inf): a negative intensity has no meaning, and the fit bounds it the same)
//   delta A      albedo coefficients, scale 1
//   gamma 27     SH light: the default light + raw
// base = render::default_params (mean face, frontal, template eta, default light), so a zero
// last layer (ResNet::init) renders the mean face. Decoded groups are stored group-major:
// each is one contiguous tensor [B, width] at the offsets of render::coefficient_layout, so
// the objective reads them as it reads the fit's coefficients. Backward maps the groups'
// gradients to raw.
#include <limits>
#include <string>
#include <vector>

#include "model/face_model.h"
#include "render/coefficients.h"
#include "tensor.h"
#include "vk/recorder.h"

namespace auface::objective {

// The range of the decoded AU intensities (network.alpha_min / alpha_max of a training config;
// the fit's --alpha-min / --alpha-max). The backward of the clamp is the projected gradient
// (shaders/head_decode.comp).
struct AlphaBounds {
  float lower = 0.0f, upper = std::numeric_limits<float>::infinity();
};

class FaceHead {
 public:
  FaceHead(vk::Context& ctx, const model::FaceModel& m, int64_t image_size, int64_t batch, AlphaBounds alpha = {});
  const AlphaBounds& alpha_bounds() const { return alpha_; }

  int64_t outputs() const { return R_; }
  int64_t batch() const { return B_; }
  struct Group {
    std::string name;
    int64_t first, width, offset;  // columns [first, first + width) of raw; offset in params
  };
  const std::vector<Group>& groups() const { return groups_; }

  // raw f32[B, R] -> params(); and dparams() -> graw f32[B, R] (overwritten).
  void record_decode(vk::Recorder& rec, const Tensor& raw) const;
  void record_backward(vk::Recorder& rec, const Tensor& raw, const Tensor& graw) const;

  const Tensor& params() const { return params_; }  // all groups, group-major (layout())
  const render::CoefficientLayout& layout() const { return layout_; }
  render::Coefficients coefficients() const { return render::Coefficients::views(params_, layout_); }
  render::Coefficients gradients() const { return render::Coefficients::views(dparams_, layout_, "d "); }
  const Tensor& dparams() const { return dparams_; }  // their gradient (written by the losses)
  Tensor group(const std::string& name) const;        // view [B, width] of params()
  Tensor group_grad(const std::string& name) const;   // view of dparams()

  // Host-side decode of one row of raw (for tests and tools), and the gradient of one decoded
  // row with respect to raw, as record_backward computes it.
  std::vector<float> decode_row(const std::vector<float>& raw_row) const;
  std::vector<float> backward_row(const std::vector<float>& raw_row, const std::vector<float>& dparams_row) const;

 private:
  int64_t B_, R_ = 0;
  AlphaBounds alpha_;
  render::CoefficientLayout layout_;
  std::vector<Group> groups_;
  std::vector<float> cols_;  // per column: base, scale, kind, group
  Tensor params_, dparams_, col_, grp_;
};

}  // namespace auface::objective
