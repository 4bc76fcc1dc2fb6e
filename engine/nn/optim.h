#pragma once
// AdamW over one flat parameter buffer with global-norm gradient clipping and a non-finite
// gradient guard, all on the device (shaders/sumsq_partial, optim_gate, adamw_step):
//   1. the global norm |g| = sqrt(sum g^2) in fixed order;
//   2. if |g| is NaN or Inf the step is skipped and counted: weights and moments are not
//      touched (a NaN anywhere makes the norm NaN, so one check covers every tensor);
//   3. else g is scaled by min(1, max_norm / |g|), the step counter advances and AdamW runs
//      (decoupled weight decay on elements [0, decay_end) only: weights, not norms/biases).
// The step counter and bias corrections live in a device buffer, so one recorded step can
// be resubmitted unchanged; the host reads the status (two dozen bytes) after a step.
// Small parameter sets (the fit's coefficients) may set a rule per element: a learning-rate
// multiplier (0 freezes the element and its moments) and box bounds applied after the step
// (projected Adam; the fit keeps the AU coefficients alpha non-negative this way).
#include <cstdint>
#include <limits>
#include <vector>

#include "tensor.h"
#include "vk/recorder.h"

namespace auface::nn {

struct AdamWOptions {
  float lr = 1e-3f, beta1 = 0.9f, beta2 = 0.999f, eps = 1e-8f;
  float weight_decay = 1e-4f;
  float max_grad_norm = 0.0f;  // 0: no clipping
};

struct ElementRule {
  float lr_scale = 1.0f;
  float lower = -std::numeric_limits<float>::max(), upper = std::numeric_limits<float>::max();
};

struct OptimStatus {
  uint32_t step = 0;     // successful steps
  uint32_t skipped = 0;  // steps skipped for a non-finite gradient
  bool last_ok = true;   // the last step's gradient was finite
  uint32_t clipped = 0;  // steps whose gradient was scaled down
  float grad_norm = 0;   // the last step's gradient norm before clipping
  float lr = 0;
};

class AdamW {
 public:
  AdamW(vk::Context& ctx, int64_t n, int64_t decay_end, AdamWOptions o);
  // Records gate + update of `params` from `grads` (both f32[n]).
  void record(vk::Recorder& rec, const Tensor& params, const Tensor& grads) const;
  OptimStatus status() const;  // reads the device state (call between submissions)
  void set_lr(float lr);       // takes effect from the next submission
  // One rule per element (n of them), or {} for none (every element: scale 1, unbounded).
  void set_rules(const std::vector<ElementRule>& rules);
  // Zeroes the moments and the counters: the next step is step 1 again (a new stage).
  void reset();
  // Restores counters (checkpoint load); moments are restored through m() and v().
  void set_counters(uint32_t step, uint32_t skipped, uint32_t clipped);
  const Tensor& state() const { return state_; }  // u32[12], shaders/optim_params.glsl
  const Tensor& m() const { return m_; }
  const Tensor& v() const { return v_; }
  const AdamWOptions& options() const { return o_; }
  int64_t size() const { return n_; }

 private:
  struct State {  // shaders/optim_params.glsl
    uint32_t step, skipped, ok, clipped;
    float grad_norm, scale, c1, c2, lr, pad[3];
  };
  static_assert(sizeof(State) == 48);
  State read() const;
  void write(const State& s);
  vk::Context* ctx_;
  int64_t n_, decay_end_;
  AdamWOptions o_;
  uint32_t groups_, chunk_;
  Tensor m_, v_, state_, partial_, rules_;
  bool has_rules_ = false;
};

}  // namespace auface::nn
