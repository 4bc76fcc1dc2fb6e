#pragma once
// Albedo (paper Eq. 2) and Lambertian spherical-harmonics shading (K = 3 bands, 9
// coefficients per colour channel) per vertex: basis, order and constants in shaders/sh.glsl.
//   C[b,v,ch] = (Tbar + B_tex delta[b])[v,ch] * sum_k gamma[b,ch,k] H_k(n[b,v])
// Backward to delta, gamma and the normals; fixed-order reductions (deterministic).
#include <array>
#include <vector>

#include "tensor.h"
#include "vk/recorder.h"

namespace auface::ops {

inline constexpr int kShCoefficients = 9;
inline constexpr int kLightCoefficients = 3 * kShCoefficients;  // gamma per image: 9 per colour channel
// gamma giving uniform white light of irradiance 1 (diffuse colour = albedo).
std::array<float, kShCoefficients> neutral_sh();

// albedo_mean f32[V,3], albedo_basis f32[A,Vp,3] (the device model's padded vertex stride,
// model::padded_vertices(V), zero rows past V) or, for a basis whose mode 3f + ch is one
// scalar field f in channel ch alone, the fields f32[A/3,Vp] (model::channel_shared_fields;
// a ninth of the bytes read), delta f32[B,A], gamma f32[B,3,9], N f32[B,V,3] -> C f32[B,V,3].
struct ShadeInputs {
  const Tensor& albedo_mean;
  const Tensor& albedo_basis;
  const Tensor& delta;
  const Tensor& gamma;
  const Tensor& N;
};
void shade_forward(vk::Recorder& rec, const ShadeInputs& in, const Tensor& C);

struct ShadeScratch {
  Tensor gT, q;                   // f32[B,Vp,3] (padded), f32[B,V,3]
  Tensor part_delta, part_gamma;  // per-vertex-chunk partial sums [chunks, B*A], [chunks, B*27]
};
// A: albedo modes.
ShadeScratch make_shade_scratch(vk::Context& ctx, int64_t B, int64_t V, int64_t A);
// gC f32[B,V,3] -> gdelta f32[B,A], ggamma f32[B,3,9], gN f32[B,V,3] (all overwritten).
struct ShadeGrads {
  const Tensor& gdelta;
  const Tensor& ggamma;
  const Tensor& gN;
};
void shade_backward(vk::Recorder& rec, const ShadeInputs& in, const Tensor& gC, const ShadeGrads& g,
                    const ShadeScratch& scratch);

namespace ref {
std::array<double, 9> sh_basis(const double n[3]);
std::vector<double> shade_forward(int64_t B, int64_t V, int64_t A, const std::vector<float>& tmean,
                                  const std::vector<float>& tbasis, const std::vector<double>& delta,
                                  const std::vector<double>& gamma, const std::vector<double>& N);
void shade_backward(int64_t B, int64_t V, int64_t A, const std::vector<float>& tmean, const std::vector<float>& tbasis,
                    const std::vector<double>& delta, const std::vector<double>& gamma, const std::vector<double>& N,
                    const std::vector<double>& gC, std::vector<double>& gdelta, std::vector<double>& ggamma,
                    std::vector<double>& gN);
}  // namespace ref

}  // namespace auface::ops
