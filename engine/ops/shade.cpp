#include "ops/shade.h"

#include <algorithm>
#include <cmath>

#include "model/device_model.h"
#include "ops/reduce.h"
#include "vk/context.h"
#include "vk/kernel.h"

namespace auface::ops {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double Y0 = 0.28209479177387814, Y1 = 0.4886025119029199, Y2A = 1.0925484305920792, Y20 = 0.31539156525252005,
                 Y22 = 0.5462742152960396;
constexpr double A0 = kPi, A1 = 2.0 * kPi / 3.0, A2 = kPi / 4.0;

struct ShadePush {  // shaders/sh.glsl
  uint32_t B, V, A, per_channel;
};
static_assert(sizeof(ShadePush) == 16);

ShadePush check(const Tensor& tmean, const Tensor& tbasis, const Tensor& delta, const Tensor& gamma, const Tensor& N) {
  if (N.rank() != 3) throw InputError("shade: normals " + N.describe() + " must be [B, V, 3]");
  const int64_t B = N.dim(0), V = N.dim(1), Vp = model::padded_vertices(V);
  if (tbasis.rank() != 3 && tbasis.rank() != 2)
    throw InputError("shade: albedo basis " + tbasis.describe() + " must be [A, Vp, 3] or, per channel, [A / 3, Vp]");
  const bool per_channel = tbasis.rank() == 2;
  const int64_t A = per_channel ? 3 * tbasis.dim(0) : tbasis.dim(0);
  N.expect({B, V, 3}, DType::f32);
  tmean.expect({V, 3}, DType::f32);
  if (per_channel)
    tbasis.expect({A / 3, Vp}, DType::f32);
  else
    tbasis.expect({A, Vp, 3}, DType::f32);
  delta.expect({B, A}, DType::f32);
  gamma.expect({B, 3, kShCoefficients}, DType::f32);
  return ShadePush{uint32_t(B), uint32_t(V), uint32_t(A), per_channel ? 1u : 0u};
}
}  // namespace

std::array<float, kShCoefficients> neutral_sh() { return {float(1.0 / (A0 * Y0)), 0, 0, 0, 0, 0, 0, 0, 0}; }

void shade_forward(vk::Recorder& rec, const ShadeInputs& in, const Tensor& C) {
  const Tensor &tmean = in.albedo_mean, &tbasis = in.albedo_basis, &delta = in.delta, &gamma = in.gamma, &N = in.N;
  const ShadePush p = check(tmean, tbasis, delta, gamma, N);
  C.expect({p.B, p.V, 3}, DType::f32);
  rec.dispatch(rec.context().kernel("shade"), {tmean, tbasis, delta, gamma, N, C}, p,
               vk::Groups{uint32_t(vk::ceil_div(p.V, 256)), p.B, 1}, "shade");  // 64 blocks of 4 per group
}

ShadeScratch make_shade_scratch(vk::Context& ctx, int64_t B, int64_t V, int64_t A) {
  // Vertex chunks for the backward's partial sums: about 1024 vertices each.
  const int64_t chunks = std::clamp<int64_t>(int64_t(vk::ceil_div(V, 1024)), 1, 64);
  return ShadeScratch{Tensor::empty(ctx, {B, model::padded_vertices(V), 3}, DType::f32, "shade gT"),
                      Tensor::empty(ctx, {B, V, 3}, DType::f32, "shade q"),
                      Tensor::empty(ctx, {chunks, std::max<int64_t>(B * A, 1)}, DType::f32, "shade partial gdelta"),
                      Tensor::empty(ctx, {chunks, B * kLightCoefficients}, DType::f32, "shade partial ggamma")};
}

void shade_backward(vk::Recorder& rec, const ShadeInputs& in, const Tensor& gC, const ShadeGrads& g,
                    const ShadeScratch& s) {
  const Tensor &tmean = in.albedo_mean, &tbasis = in.albedo_basis, &delta = in.delta, &gamma = in.gamma, &N = in.N;
  const Tensor &gdelta = g.gdelta, &ggamma = g.ggamma, &gN = g.gN;
  const ShadePush p = check(tmean, tbasis, delta, gamma, N);
  for (const Tensor* t : {&gC, &gN, &s.q}) t->expect({p.B, p.V, 3}, DType::f32);
  s.gT.expect({p.B, model::padded_vertices(p.V), 3}, DType::f32);
  gdelta.expect({p.B, p.A}, DType::f32);
  ggamma.expect({p.B, 3, kShCoefficients}, DType::f32);
  vk::Context& ctx = rec.context();
  rec.dispatch(ctx.kernel("shade_bwd_vertex"), {tmean, tbasis, delta, gamma, N, gC, s.gT, s.q, gN}, p,
               vk::Groups{uint32_t(vk::ceil_div(p.V, 256)), p.B, 1}, "shade_bwd/vertex");  // 64 blocks per group
  const int64_t chunks = s.part_gamma.dim(0), BA = int64_t(p.B) * p.A, BG = int64_t(p.B) * kLightCoefficients;
  if (s.part_delta.numel() < chunks * BA || s.part_gamma.numel() != chunks * BG)
    throw InputError("shade_backward: scratch was made for other sizes (make_shade_scratch(B, V, A))");
  rec.dispatch(
      ctx.kernel("shade_bwd_partial"), {tbasis, N, s.gT, s.q, s.part_delta, s.part_gamma}, p,
      vk::Groups{uint32_t(vk::ceil_div(vk::ceil_div(p.A, p.per_channel ? 9 : 4) + 3, 64)), uint32_t(chunks), p.B},
      "shade_bwd/partial");
  if (BA > 0) sum_rows(rec, s.part_delta, chunks, gdelta, "shade_bwd/sum_delta");
  sum_rows(rec, s.part_gamma, chunks, ggamma, "shade_bwd/sum_gamma");
}

namespace ref {

std::array<double, 9> sh_basis(const double n[3]) {
  const double x = n[0], y = n[1], z = n[2];
  return {A0 * Y0,
          A1 * Y1 * y,
          A1 * Y1 * z,
          A1 * Y1 * x,
          A2 * Y2A * x * y,
          A2 * Y2A * y * z,
          A2 * Y20 * (3 * z * z - 1),
          A2 * Y2A * x * z,
          A2 * Y22 * (x * x - y * y)};
}

namespace {
std::vector<double> albedo(int64_t B, int64_t V, int64_t A, const std::vector<float>& tmean,
                           const std::vector<float>& tbasis, const std::vector<double>& delta) {
  std::vector<double> T(static_cast<size_t>(B * V * 3));
  for (int64_t b = 0; b < B; ++b)
    for (int64_t i = 0; i < 3 * V; ++i) {
      double t = tmean[i];
      for (int64_t j = 0; j < A; ++j) t += delta[b * A + j] * tbasis[j * 3 * V + i];
      T[b * 3 * V + i] = t;
    }
  return T;
}
}  // namespace

std::vector<double> shade_forward(int64_t B, int64_t V, int64_t A, const std::vector<float>& tmean,
                                  const std::vector<float>& tbasis, const std::vector<double>& delta,
                                  const std::vector<double>& gamma, const std::vector<double>& N) {
  const auto T = albedo(B, V, A, tmean, tbasis, delta);
  std::vector<double> C(T.size());
  for (int64_t b = 0; b < B; ++b)
    for (int64_t v = 0; v < V; ++v) {
      const auto H = sh_basis(&N[(b * V + v) * 3]);
      for (int ch = 0; ch < 3; ++ch) {
        double e = 0;
        for (int k = 0; k < 9; ++k) e += gamma[(b * 3 + ch) * 9 + k] * H[k];
        C[(b * V + v) * 3 + ch] = T[(b * V + v) * 3 + ch] * e;
      }
    }
  return C;
}

void shade_backward(int64_t B, int64_t V, int64_t A, const std::vector<float>& tmean, const std::vector<float>& tbasis,
                    const std::vector<double>& delta, const std::vector<double>& gamma, const std::vector<double>& N,
                    const std::vector<double>& gC, std::vector<double>& gdelta, std::vector<double>& ggamma,
                    std::vector<double>& gN) {
  const auto T = albedo(B, V, A, tmean, tbasis, delta);
  gdelta.assign(static_cast<size_t>(B * A), 0.0);
  ggamma.assign(static_cast<size_t>(B * kLightCoefficients), 0.0);
  gN.assign(static_cast<size_t>(B * V * 3), 0.0);
  for (int64_t b = 0; b < B; ++b)
    for (int64_t v = 0; v < V; ++v) {
      const double* n = &N[(b * V + v) * 3];
      const auto H = sh_basis(n);
      for (int ch = 0; ch < 3; ++ch) {
        const double* g = &gamma[(b * 3 + ch) * 9];
        double e = 0;
        for (int k = 0; k < 9; ++k) e += g[k] * H[k];
        const size_t o = (b * V + v) * 3 + ch;
        const double gT = gC[o] * e, q = gC[o] * T[o];
        for (int64_t j = 0; j < A; ++j) gdelta[b * A + j] += gT * tbasis[j * 3 * V + v * 3 + ch];
        for (int k = 0; k < 9; ++k) ggamma[(b * 3 + ch) * 9 + k] += q * H[k];
        // dE/dn
        const double x = n[0], y = n[1], z = n[2];
        const double dx = A1 * Y1 * g[3] + A2 * Y2A * (g[4] * y + g[7] * z) + A2 * Y22 * g[8] * 2 * x;
        const double dy = A1 * Y1 * g[1] + A2 * Y2A * (g[4] * x + g[5] * z) - A2 * Y22 * g[8] * 2 * y;
        const double dz = A1 * Y1 * g[2] + A2 * Y2A * (g[5] * y + g[7] * x) + A2 * Y20 * g[6] * 6 * z;
        gN[(b * V + v) * 3] += q * dx;
        gN[(b * V + v) * 3 + 1] += q * dy;
        gN[(b * V + v) * 3 + 2] += q * dz;
      }
    }
}

}  // namespace ref

}  // namespace auface::ops
