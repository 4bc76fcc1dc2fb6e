#include "ops/elementwise.h"

#include <algorithm>

#include "ops/dense_checks.h"
#include "vk/context.h"
#include "vk/kernel.h"

namespace auface::ops {

using detail::require_f32;
using detail::vec4_ok;
using vk::ceil_div;

void axpy(vk::Recorder& rec, float alpha, const Tensor& x, const Tensor& y) {
  require_f32(x, "axpy");
  require_f32(y, "axpy");
  if (x.numel() != y.numel())
    throw InputError("axpy: " + x.describe() + " and " + y.describe() + " differ in element count");
  vk::Context& ctx = rec.context();
  struct Push {
    uint32_t n;
    float alpha;
  };
  static_assert(sizeof(Push) == 8);
  const bool v4 = vec4_ok(x) && vec4_ok(y);
  const uint32_t n = static_cast<uint32_t>(v4 ? x.numel() / 4 : x.numel());
  const auto& k = ctx.kernel(v4 ? "axpy_vec4" : "axpy");
  rec.dispatch(k, {x, y}, Push{n, alpha}, vk::groups_1d(ctx, ceil_div(n, 1024)), "axpy");
}

void iota(vk::Recorder& rec, const Tensor& out, uint32_t start) {
  if (out.dtype() != DType::u32) throw InputError("iota: tensor " + out.describe() + " must be u32");
  vk::Context& ctx = rec.context();
  struct Push {
    uint32_t n, start;
  };
  const uint32_t n = static_cast<uint32_t>(out.numel());
  rec.dispatch(ctx.kernel("iota"), {out}, Push{n, start}, vk::groups_1d(ctx, ceil_div(n, 64)), "iota");
}

void copy_vec4(vk::Recorder& rec, const Tensor& src, const Tensor& dst) {
  require_f32(src, "copy_vec4");
  require_f32(dst, "copy_vec4");
  if (src.numel() != dst.numel() || !vec4_ok(src) || !vec4_ok(dst))
    throw InputError("copy_vec4: " + src.describe() + " -> " + dst.describe() +
                     " needs equal element counts that are multiples of 4, 16-byte aligned");
  vk::Context& ctx = rec.context();
  struct Push {
    uint32_t n4;
  };
  const uint32_t n4 = static_cast<uint32_t>(src.numel() / 4);
  rec.dispatch(ctx.kernel("copy_vec4"), {src, dst}, Push{n4}, vk::groups_1d(ctx, ceil_div(n4, 1024)), "copy_vec4");
}

}  // namespace auface::ops
