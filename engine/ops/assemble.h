#pragma once
// Shape assembly (paper Eq. 3, 5, 6), batched over B images:
//   S[b] = mean + B_id beta[b] + sum_k alpha[b,k] sum_m eta[b,k,m] W_k (.) B_exp[m]
// Forward: shaders/assemble.comp. Backward (to beta, eta, alpha): assemble_bwd_*.comp, with
// the derivation in assemble_bwd_partial.comp. All reductions in a fixed order: two runs
// give bit-identical gradients.
#include <vector>

#include "model/device_model.h"
#include "tensor.h"
#include "vk/recorder.h"

namespace auface::ops {

struct AssembleDims {
  int64_t B, V, N, M, K;
};
AssembleDims assemble_dims(const model::DeviceModel& m, const Tensor& beta);

// beta f32[B,N], eta f32[B,K,M], alpha f32[B,K] -> S f32[B,V,3].
void assemble_forward(vk::Recorder& rec, const model::DeviceModel& m, const Tensor& beta, const Tensor& eta,
                      const Tensor& alpha, const Tensor& S);

// Scratch for the backward: G f32[B,K,M] and the per-chunk partial sums.
struct AssembleScratch {
  Tensor G;
  Tensor part_beta, part_G;  // per-chunk partial sums (assemble_bwd_partial.comp)
  int64_t chunk = 0;         // 4-vertex blocks per chunk
};
AssembleScratch make_assemble_scratch(vk::Context& ctx, const AssembleDims& d);

// gS f32[B,V,3] -> gbeta f32[B,N], geta f32[B,K,M], galpha f32[B,K] (overwritten, not added).
void assemble_backward(vk::Recorder& rec, const model::DeviceModel& m, const Tensor& eta, const Tensor& alpha,
                       const Tensor& gS, const Tensor& gbeta, const Tensor& geta, const Tensor& galpha,
                       const AssembleScratch& scratch);

// CPU reference in double precision (row-major arrays with the shapes above).
namespace ref {
std::vector<double> assemble_forward(const model::FaceModel& m, int64_t B, const std::vector<double>& beta,
                                     const std::vector<double>& eta, const std::vector<double>& alpha);
void assemble_backward(const model::FaceModel& m, int64_t B, const std::vector<double>& eta,
                       const std::vector<double>& alpha, const std::vector<double>& gS, std::vector<double>& gbeta,
                       std::vector<double>& geta, std::vector<double>& galpha);
}  // namespace ref

}  // namespace auface::ops
