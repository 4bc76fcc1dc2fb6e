#include "nn/optim.h"

#include <algorithm>
#include <cstring>

#include "vk/context.h"
#include "vk/kernel.h"

namespace auface::nn {

AdamW::AdamW(vk::Context& ctx, int64_t n, int64_t decay_end, AdamWOptions o)
    : ctx_(&ctx), n_(n), decay_end_(decay_end), o_(o) {
  if (n < 1 || n >= (int64_t(1) << 32))
    throw InputError("AdamW: parameter count " + std::to_string(n) + " out of range");
  if (decay_end < 0 || decay_end > n) throw InputError("AdamW: decay_end outside the parameters");
  if (!(o.lr >= 0) || !(o.beta1 >= 0 && o.beta1 < 1) || !(o.beta2 >= 0 && o.beta2 < 1) || !(o.eps > 0) ||
      !(o.weight_decay >= 0) || !(o.max_grad_norm >= 0))
    throw InputError("AdamW: lr, weight decay and max_grad_norm must be >= 0, betas in [0, 1), eps > 0");
  // Partial sums of squares: about 1024 groups of at least 4096 elements.
  chunk_ = uint32_t(std::max<int64_t>(4096, vk::ceil_div(n, 1024)));
  groups_ = uint32_t(vk::ceil_div(n, chunk_));
  m_ = Tensor::empty(ctx, {n}, DType::f32, "adamw m");
  v_ = Tensor::empty(ctx, {n}, DType::f32, "adamw v");
  m_.fill(0.0f);
  v_.fill(0.0f);
  partial_ = Tensor::empty(ctx, {int64_t(groups_)}, DType::f32, "adamw norm partials");
  state_ = Tensor::empty(ctx, {12}, DType::u32, "adamw state");
  rules_ = Tensor::empty(ctx, {1, 4}, DType::f32, "adamw rules (none)");
  rules_.fill(0.0f);
  State s{};
  s.lr = o.lr;
  s.scale = 1;
  s.ok = 1;
  write(s);
}

AdamW::State AdamW::read() const {
  const auto raw = state_.download<uint32_t>();
  State s;
  std::memcpy(&s, raw.data(), sizeof(State));
  return s;
}

void AdamW::write(const State& s) {
  std::vector<uint32_t> raw(12);
  std::memcpy(raw.data(), &s, sizeof(State));
  state_.upload(raw);
}

void AdamW::record(vk::Recorder& rec, const Tensor& params, const Tensor& grads) const {
  for (const Tensor* t : {&params, &grads})
    if (t->dtype() != DType::f32 || t->numel() != n_)
      throw InputError("AdamW: " + t->describe() + " must be f32[" + std::to_string(n_) + "]");
  vk::Context& ctx = rec.context();
  struct Part {
    uint32_t n, chunk, groups;
  };
  rec.dispatch(ctx.kernel("sumsq_partial"), {grads, partial_}, Part{uint32_t(n_), chunk_, groups_},
               vk::groups_1d(ctx, groups_), "optim/grad_norm");
  struct Gate {
    uint32_t groups;
    float max_norm, beta1, beta2;
  };
  rec.dispatch(ctx.kernel("optim_gate"), {partial_, state_}, Gate{groups_, o_.max_grad_norm, o_.beta1, o_.beta2},
               vk::Groups{1, 1, 1}, "optim/gate");
  struct Step {
    uint32_t n, decay_end;
    float beta1, beta2, eps, wd;
    uint32_t rules;
  };
  rec.dispatch(
      ctx.kernel("adamw_step"), {params, grads, m_, v_, state_, rules_},
      Step{uint32_t(n_), uint32_t(decay_end_), o_.beta1, o_.beta2, o_.eps, o_.weight_decay, has_rules_ ? 1u : 0u},
      vk::groups_1d(ctx, vk::ceil_div(n_, 256)), "optim/adamw");
}

OptimStatus AdamW::status() const {
  const State s = read();
  return OptimStatus{s.step, s.skipped, s.ok != 0, s.clipped, s.grad_norm, s.lr};
}

void AdamW::set_lr(float lr) {
  if (!(lr >= 0)) throw InputError("AdamW: learning rate must be >= 0");
  State s = read();
  s.lr = lr;
  write(s);
}

void AdamW::set_rules(const std::vector<ElementRule>& rules) {
  if (rules.empty()) {
    has_rules_ = false;
    return;
  }
  if (int64_t(rules.size()) != n_)
    throw InputError("AdamW: " + std::to_string(rules.size()) + " element rules for " + std::to_string(n_) +
                     " parameters");
  std::vector<float> packed;
  packed.reserve(rules.size() * 4);
  for (const auto& r : rules) {
    if (!(r.lr_scale >= 0) || !(r.lower <= r.upper))
      throw InputError("AdamW: an element rule needs lr_scale >= 0 and lower <= upper");
    packed.insert(packed.end(), {r.lr_scale, r.lower, r.upper, 0.0f});
  }
  if (rules_.numel() != n_ * 4) rules_ = Tensor::empty(*ctx_, {n_, 4}, DType::f32, "adamw rules");
  rules_.upload(packed);
  has_rules_ = true;
}

void AdamW::reset() {
  m_.fill(0.0f);
  v_.fill(0.0f);
  State s = read();
  s.step = s.skipped = s.clipped = 0;
  s.ok = 1;
  s.scale = 1;
  write(s);
}

void AdamW::set_counters(uint32_t step, uint32_t skipped, uint32_t clipped) {
  State s = read();
  s.step = step, s.skipped = skipped, s.clipped = clipped;
  write(s);
}

}  // namespace auface::nn
