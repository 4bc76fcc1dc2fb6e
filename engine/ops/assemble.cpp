#include "ops/assemble.h"

#include <algorithm>

#include "kernel_limits.h"
#include "ops/reduce.h"
#include "vk/context.h"
#include "vk/kernel.h"

namespace auface::ops {

namespace {

struct AssemblePush {  // shaders/assemble.glsl
  uint32_t B, V, N, M, K;
};
static_assert(sizeof(AssemblePush) == 20);

AssemblePush push_of(const AssembleDims& d) {
  return AssemblePush{uint32_t(d.B), uint32_t(d.V), uint32_t(d.N), uint32_t(d.M), uint32_t(d.K)};
}

// vec4 of assemble.comp's shared a_mk table per image.
int64_t amk_vec4(const AssembleDims& d) { return d.M * ((d.K + 3) / 4); }

int64_t blocks_of(const AssembleDims& d) { return model::padded_vertices(d.V) / 4; }  // 4-vertex blocks

}  // namespace

AssembleDims assemble_dims(const model::DeviceModel& m, const Tensor& beta) {
  if (beta.rank() != 2) throw InputError("assemble: beta " + beta.describe() + " must be [B, N]");
  AssembleDims d{beta.dim(0), m.V, m.N, m.M, m.K};
  if (m.Vp != model::padded_vertices(m.V))
    throw Error("assemble: the device model's vertex stride is not padded_vertices(V)");
  m.id_basis.expect({m.N, m.Vp, 3}, DType::f32);
  m.exp_basis.expect({m.M, m.Vp, 3}, DType::f32);
  m.au_masks.expect({m.K, m.Vp}, DType::f32);
  if (d.K < 1 || d.K > int64_t(AUFACE_MAX_AUS))
    throw InputError("assemble: the kernel handles 1 to " + std::to_string(AUFACE_MAX_AUS) + " AUs (model has " +
                     std::to_string(d.K) + ")");
  if (amk_vec4(d) > int64_t(AUFACE_ASSEMBLE_AMK_VEC4(1)))
    throw InputError("assemble: M x ceil(K / 4) = " + std::to_string(amk_vec4(d)) + " exceeds the kernel's " +
                     std::to_string(AUFACE_ASSEMBLE_AMK_VEC4(1)) + " (shared a_mk table)");
  if (d.B < 1 || d.B > 65535) throw InputError("assemble: batch size must be 1..65535");
  return d;
}

void assemble_forward(vk::Recorder& rec, const model::DeviceModel& m, const Tensor& beta, const Tensor& eta,
                      const Tensor& alpha, const Tensor& S) {
  const AssembleDims d = assemble_dims(m, beta);
  beta.expect({d.B, d.N}, DType::f32);
  eta.expect({d.B, d.K, d.M}, DType::f32);
  alpha.expect({d.B, d.K}, DType::f32);
  S.expect({d.B, d.V, 3}, DType::f32);
  vk::Context& ctx = rec.context();
  // K specialises the kernel (its loops over AUs unroll); one pipeline per model's K.
  // Images per invocation: 4 (each basis load serves 4 images) when the batch has them and
  // their a_mk tables fit the kernel's shared memory, else 1.
  const uint32_t ib = d.B >= 4 && amk_vec4(d) <= int64_t(AUFACE_ASSEMBLE_AMK_VEC4(4) / 4) ? 4 : 1;
  const auto& kernel = ctx.kernel("assemble", vk::SpecConstants{}.set(0, uint32_t(d.K)).set(1, ib));
  rec.dispatch(kernel, {m.mean, m.id_basis, m.exp_basis, m.au_masks, beta, eta, alpha, S}, push_of(d),
               vk::Groups{uint32_t(vk::ceil_div(blocks_of(d), 64)), uint32_t(vk::ceil_div(d.B, ib)), 1}, "assemble");
}

AssembleScratch make_assemble_scratch(vk::Context& ctx, const AssembleDims& d) {
  // Chunks of the backward's partial sums: about 512 vertices (128 blocks) each, so a face
  // has a dozen (enough workgroups at B = 1) and the partials stay small.
  const int64_t blocks = blocks_of(d);
  const int64_t chunks = std::clamp<int64_t>(int64_t(vk::ceil_div(blocks, 128)), 1, 64);
  const int64_t chunk = int64_t(vk::ceil_div(blocks, chunks));
  return AssembleScratch{Tensor::empty(ctx, {d.B, d.K, d.M}, DType::f32, "assemble G"),
                         Tensor::empty(ctx, {chunks, d.B * d.N}, DType::f32, "assemble partial gbeta"),
                         Tensor::empty(ctx, {chunks, d.B * d.K * d.M}, DType::f32, "assemble partial G"), chunk};
}

void assemble_backward(vk::Recorder& rec, const model::DeviceModel& m, const Tensor& eta, const Tensor& alpha,
                       const Tensor& gS, const Tensor& gbeta, const Tensor& geta, const Tensor& galpha,
                       const AssembleScratch& s) {
  const AssembleDims d = assemble_dims(m, gbeta);
  gbeta.expect({d.B, d.N}, DType::f32);
  eta.expect({d.B, d.K, d.M}, DType::f32);
  alpha.expect({d.B, d.K}, DType::f32);
  gS.expect({d.B, d.V, 3}, DType::f32);
  geta.expect({d.B, d.K, d.M}, DType::f32);
  galpha.expect({d.B, d.K}, DType::f32);
  s.G.expect({d.B, d.K, d.M}, DType::f32);
  const int64_t chunks = s.part_beta.dim(0);
  s.part_beta.expect({chunks, d.B * d.N}, DType::f32);
  s.part_G.expect({chunks, d.B * d.K * d.M}, DType::f32);
  if (chunks * s.chunk < blocks_of(d)) throw InputError("assemble_backward: scratch was made for another model");
  vk::Context& ctx = rec.context();
  const AssemblePush p = push_of(d);
  // Partial sums per vertex chunk (K specialises the kernel), then the chunks added in order.
  struct PartialPush {
    uint32_t B, V, N, M, K, chunk;
  };
  static_assert(sizeof(PartialPush) == 24);
  rec.dispatch(ctx.kernel("assemble_bwd_partial", vk::SpecConstants{}.set(0, uint32_t(d.K))),
               {m.id_basis, m.exp_basis, m.au_masks, gS, s.part_beta, s.part_G},
               PartialPush{p.B, p.V, p.N, p.M, p.K, uint32_t(s.chunk)},
               vk::Groups{uint32_t(vk::ceil_div(vk::ceil_div(d.N, 4) + vk::ceil_div(d.M, 4), 64)), uint32_t(chunks),
                          uint32_t(d.B)},
               "assemble_bwd/partial");
  sum_rows(rec, s.part_beta, chunks, gbeta, "assemble_bwd/sum_beta");
  sum_rows(rec, s.part_G, chunks, s.G, "assemble_bwd/sum_G");
  rec.dispatch(ctx.kernel("assemble_bwd_coef"), {eta, alpha, s.G, geta, galpha}, p,
               vk::Groups{uint32_t(vk::ceil_div(d.B * d.K, 64)), 1, 1}, "assemble_bwd/coef");
}

namespace ref {

std::vector<double> assemble_forward(const model::FaceModel& m, int64_t B, const std::vector<double>& beta,
                                     const std::vector<double>& eta, const std::vector<double>& alpha) {
  const int64_t V = m.vertices, N = m.identity_modes(), M = m.expression_shapes(), K = m.au_count();
  std::vector<double> S(static_cast<size_t>(B * V * 3));
  for (int64_t b = 0; b < B; ++b)
    for (int64_t v = 0; v < V; ++v)
      for (int c = 0; c < 3; ++c) {
        double s = m.mean[3 * v + c];
        for (int64_t n = 0; n < N; ++n) s += beta[b * N + n] * m.id_basis[(n * V + v) * 3 + c];
        for (int64_t k = 0; k < K; ++k)
          for (int64_t e = 0; e < M; ++e)
            s += alpha[b * K + k] * eta[(b * K + k) * M + e] * m.au_masks[k * V + v] * m.exp_basis[(e * V + v) * 3 + c];
        S[(b * V + v) * 3 + c] = s;
      }
  return S;
}

void assemble_backward(const model::FaceModel& m, int64_t B, const std::vector<double>& eta,
                       const std::vector<double>& alpha, const std::vector<double>& gS, std::vector<double>& gbeta,
                       std::vector<double>& geta, std::vector<double>& galpha) {
  const int64_t V = m.vertices, N = m.identity_modes(), M = m.expression_shapes(), K = m.au_count();
  gbeta.assign(static_cast<size_t>(B * N), 0.0);
  geta.assign(static_cast<size_t>(B * K * M), 0.0);
  galpha.assign(static_cast<size_t>(B * K), 0.0);
  for (int64_t b = 0; b < B; ++b)
    for (int64_t v = 0; v < V; ++v)
      for (int c = 0; c < 3; ++c) {
        const double g = gS[(b * V + v) * 3 + c];
        for (int64_t n = 0; n < N; ++n) gbeta[b * N + n] += g * m.id_basis[(n * V + v) * 3 + c];
        for (int64_t k = 0; k < K; ++k)
          for (int64_t e = 0; e < M; ++e) {
            const double wb = g * m.au_masks[k * V + v] * m.exp_basis[(e * V + v) * 3 + c];
            geta[(b * K + k) * M + e] += alpha[b * K + k] * wb;
            galpha[b * K + k] += eta[(b * K + k) * M + e] * wb;
          }
      }
}

}  // namespace ref

}  // namespace auface::ops
