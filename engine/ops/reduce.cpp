#include "ops/reduce.h"

#include <algorithm>

#include "ops/dense_checks.h"
#include "vk/context.h"
#include "vk/kernel.h"

namespace auface::ops {

using detail::require_f32;
using detail::vec4_ok;
using vk::ceil_div;

SumPlan sum_plan(int64_t n, bool vec4) {
  // Enough groups to fill a GPU, each with at least 16 Ki elements (64 per invocation);
  // the chunk is a multiple of the unrolled loop's stride so every group starts aligned.
  const int64_t units = std::max<int64_t>(vec4 ? n / 4 : n, 1);
  const int64_t stride = vec4 ? 512 : 1024;
  const int64_t groups = std::clamp<int64_t>(ceil_div(units, vec4 ? 4096 : 16384), 1, 1024);
  const int64_t chunk = ceil_div(ceil_div(units, groups), stride) * stride;
  return SumPlan{vec4, static_cast<uint32_t>(ceil_div(units, chunk)), static_cast<uint32_t>(chunk)};
}

SumPlan sum_plan(const Tensor& x) { return sum_plan(x.numel(), vec4_ok(x) && x.numel() > 0); }

int64_t sum_scratch_elements(int64_t n) { return std::max(sum_plan(n, false).groups, sum_plan(n, n % 4 == 0).groups); }

Tensor make_sum_scratch(vk::Context& ctx, int64_t n) {
  return Tensor::empty(ctx, {sum_scratch_elements(n)}, DType::f32, "sum scratch");
}

void sum(vk::Recorder& rec, const Tensor& x, const Tensor& out, const Tensor& scratch) {
  require_f32(x, "sum");
  require_f32(out, "sum");
  require_f32(scratch, "sum");
  if (out.numel() != 1) throw InputError("sum: output " + out.describe() + " must have one element");
  const SumPlan plan = sum_plan(x);
  if (scratch.numel() < plan.groups)
    throw InputError("sum: scratch " + scratch.describe() + " needs " + std::to_string(plan.groups) + " elements");
  vk::Context& ctx = rec.context();
  struct Push {
    uint32_t n, chunk, groups;
  };
  static_assert(sizeof(Push) == 12);
  const auto& first = ctx.kernel(plan.vec4 ? "reduce_sum_vec4" : "reduce_sum");
  const uint32_t n = static_cast<uint32_t>(plan.vec4 ? x.numel() / 4 : x.numel());
  if (plan.groups == 1) {
    rec.dispatch(first, {x, out}, Push{n, plan.chunk, 1}, vk::Groups{1, 1, 1}, "sum");
    return;
  }
  const Tensor partial = scratch.view(0, {plan.groups});
  rec.dispatch(first, {x, partial}, Push{n, plan.chunk, plan.groups}, vk::groups_1d(ctx, plan.groups), "sum/partials");
  rec.dispatch(ctx.kernel("reduce_sum"), {partial, out}, Push{plan.groups, plan.groups, 1}, vk::Groups{1, 1, 1},
               "sum/final");
}

void sum_rows(vk::Recorder& rec, const Tensor& x, int64_t rows, const Tensor& out, const std::string& label) {
  require_f32(x, "sum_rows");
  require_f32(out, "sum_rows");
  const int64_t n = out.numel();
  if (rows < 1 || x.numel() < rows * n)
    throw InputError("sum_rows: " + x.describe() + " does not hold " + std::to_string(rows) + " rows of " +
                     std::to_string(n));
  struct Push {
    uint32_t rows, n;
  };
  rec.dispatch(rec.context().kernel("sum_rows"), {x, out}, Push{uint32_t(rows), uint32_t(n)},
               vk::groups_1d(rec.context(), ceil_div(n, 256)), label);
}

}  // namespace auface::ops
