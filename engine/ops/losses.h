#pragma once
// Loss terms. Each writes its value to its own loss tensor. The landmark and regulariser
// terms ADD their gradient into the tensors they are given (the caller zeroes or overwrites
// them first), so terms combine in any order with deterministic results; the photometric
// term, the only writer of its per-pixel gradient, overwrites it.
#include <string>
#include <vector>

#include "tensor.h"
#include "vk/recorder.h"

namespace auface::ops {

// Per-landmark weights: "uniform", or "deep3d" (Deep3DFaceRecon's: 20 on the nose 28-30 and
// the inner lips 60-67, 1 elsewhere); the loss normalises by their sum.
std::vector<float> landmark_weights(const std::string& preset);  // "uniform" | "deep3d"

// Eq. 14 (squared, weighted, mean over images; shaders/landmark_loss.comp).
// X f32[B,V,3], landmarks u32[L] (every image) or u32[B,L] (one vertex list per image),
// target f32[B,L,2], weights f32[L];
// gX f32[B,V,3] accumulated; img_loss f32[B] (unweighted by lambda); loss f32[1].
void landmark_loss(vk::Recorder& rec, const Tensor& X, const Tensor& landmarks, const Tensor& target,
                   const Tensor& weights, float lambda, const Tensor& gX, const Tensor& img_loss, const Tensor& loss);

// Eq. 16 term lambda / B * |x|^2 for x f32[B, n] (squared, like Deep3DFaceRecon: a gradient
// at zero); g accumulated; loss f32[1]; scratch from make_l2_reg_scratch(x.numel()).
Tensor make_l2_reg_scratch(vk::Context& ctx, int64_t numel);
void l2_reg(vk::Recorder& rec, const Tensor& x, float lambda, const Tensor& g, const Tensor& loss,
            const Tensor& scratch);

// Eq. 13 (shaders/photo_loss.comp): lambda sum_p A_p |I_hat - I|_p / max(sum_p A_p, 1) with
// A = mask x coverage (rast's triangle id > 0) and Deep3DFaceRecon's per-pixel norm
// sqrt(|d|^2 + 1e-8). rendered, target f32[B,H,W,3], mask f32[B,H,W], rast f32[B,H,W,4];
// grad f32[B,H,W,3] overwritten; loss f32[1]; scratch from make_photo_scratch(B*H*W).
Tensor make_photo_scratch(vk::Context& ctx, int64_t pixels);
void photometric_loss(vk::Recorder& rec, const Tensor& rendered, const Tensor& target, const Tensor& mask,
                      const Tensor& rast, float lambda, const Tensor& grad, const Tensor& loss, const Tensor& scratch);

namespace ref {
double photometric_loss(const std::vector<double>& rendered, const std::vector<double>& target,
                        const std::vector<double>& mask, const std::vector<double>& rast, double lambda,
                        std::vector<double>& grad);
double landmark_loss(int64_t B, int64_t V, const std::vector<double>& X, const std::vector<uint32_t>& lm,
                     const std::vector<double>& target, const std::vector<double>& w, double lambda,
                     std::vector<double>& gX);
}  // namespace ref

}  // namespace auface::ops
