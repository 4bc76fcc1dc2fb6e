#include "ops/gemm.h"

#include <algorithm>

#include "ops/dense_checks.h"
#include "vk/context.h"
#include "vk/kernel.h"

namespace auface::ops {

using detail::require_f32;
using detail::vec4_ok;
using vk::ceil_div;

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
  if (ctx.kernel_variant() == "cpu" && (K % 4 != 0 || N % 4 != 0 || !vec4_ok(A) || !vec4_ok(B))) {
    // The cpu build of sgemm reads rows as vec4; other shapes and offsets take the staged core.
    gemm_strided(rec, GemmStrides{M, N, K, K, 1, N, 1, N, 1}, A, B, C, Tensor(), alpha, beta);
    return;
  }
  rec.dispatch(ctx.kernel("sgemm"), {A, B, C}, p, g, "sgemm");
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
