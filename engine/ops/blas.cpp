#include "ops/blas.h"

#include <algorithm>
#include <limits>

#include "vk/context.h"
#include "vk/kernel.h"

namespace auface::ops {

using vk::ceil_div;

static void require_f32(const Tensor& t, const char* op) {
  if (!t.defined()) throw Error(std::string(op) + ": undefined tensor");
  if (t.dtype() != DType::f32) throw InputError(std::string(op) + ": tensor " + t.describe() + " must be f32");
  if (t.numel() > std::numeric_limits<uint32_t>::max() / 2)
    throw InputError(std::string(op) + ": tensor " + t.describe() + " is too large for 32-bit indexing; split it");
}

static bool vec4_ok(const Tensor& t) { return t.numel() % 4 == 0 && t.view().offset % 16 == 0; }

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

void gemm(vk::Recorder& rec, const Tensor& A, const Tensor& B, const Tensor& C, float alpha, float beta) {
  for (const Tensor* t : {&A, &B, &C}) {
    require_f32(*t, "gemm");
    if (t->rank() != 2) throw InputError("gemm: " + t->describe() + " must be a matrix");
  }
  const int64_t M = A.dim(0), K = A.dim(1), N = B.dim(1);
  if (B.dim(0) != K || C.dim(0) != M || C.dim(1) != N)
    throw InputError("gemm: shapes do not chain: A " + shape_str(A.shape()) + " x B " + shape_str(B.shape()) +
                     " -> C " + shape_str(C.shape()));
  vk::Context& ctx = rec.context();
  struct Push {
    uint32_t M, N, K, lda, ldb, ldc;
    float alpha, beta;
  };
  static_assert(sizeof(Push) == 32);
  const Push p{static_cast<uint32_t>(M),
               static_cast<uint32_t>(N),
               static_cast<uint32_t>(K),
               static_cast<uint32_t>(K),
               static_cast<uint32_t>(N),
               static_cast<uint32_t>(N),
               alpha,
               beta};
  const vk::Groups g{static_cast<uint32_t>(ceil_div(N, 64)), static_cast<uint32_t>(ceil_div(M, 64)), 1};
  rec.dispatch(ctx.kernel("sgemm"), {A, B, C}, p, g, "sgemm");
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

void gemm_strided(vk::Recorder& rec, const GemmStrides& g, const Tensor& A, const Tensor& B, const Tensor& C,
                  const Tensor& bias, float alpha, float beta) {
  for (const Tensor* t : {&A, &B, &C}) require_f32(*t, "gemm_strided");
  if (g.M < 1 || g.N < 1 || g.K < 1 || g.batches < 1 || g.batches > 65535)
    throw InputError("gemm_strided: sizes must be positive (M " + std::to_string(g.M) + ", N " + std::to_string(g.N) +
                     ", K " + std::to_string(g.K) + ", batches " + std::to_string(g.batches) + ")");
  // Largest element each operand touches, so a wrong stride is an error, not a silent drop.
  auto last = [&](int64_t z, int64_t sr, int64_t sc, int64_t rows, int64_t cols) {
    return (g.batches - 1) * z + (rows - 1) * sr + (cols - 1) * sc;
  };
  const int64_t la = last(g.a_z, g.a_m, g.a_k, g.M, g.K), lb = last(g.b_z, g.b_k, g.b_n, g.K, g.N),
                lc = last(g.c_z, g.c_m, g.c_n, g.M, g.N);
  if (la >= A.numel() || lb >= B.numel() || lc >= C.numel())
    throw InputError("gemm_strided: strides reach past " + (la >= A.numel()   ? A.describe()
                                                            : lb >= B.numel() ? B.describe()
                                                                              : C.describe()));
  if (bias.defined()) {
    require_f32(bias, "gemm_strided");
    if (bias.numel() < g.N)
      throw InputError("gemm_strided: bias " + bias.describe() + " needs " + std::to_string(g.N) + " values");
  }
  struct Push {
    uint32_t M, N, K, sa_m, sa_k, sb_k, sb_n, sc_m, sc_n, sa_z, sb_z, sc_z;
    float alpha, beta;
    uint32_t has_bias;
  };
  static_assert(sizeof(Push) == 60);
  auto u = [](int64_t v) { return static_cast<uint32_t>(v); };
  const Push p{u(g.M),   u(g.N),   u(g.K),   u(g.a_m), u(g.a_k),
               u(g.b_k), u(g.b_n), u(g.c_m), u(g.c_n), u(g.a_z),
               u(g.b_z), u(g.c_z), alpha,    beta,     bias.defined() ? 1u : 0u};
  const vk::Groups grid{u(ceil_div(g.N, 64)), u(ceil_div(g.M, 64)), u(g.batches)};
  rec.dispatch(rec.context().kernel("sgemm_strided"), {A, B, C, bias.defined() ? bias : A}, p, grid, "sgemm_strided");
}

}  // namespace auface::ops
