#pragma once
// Rigid transform + weak-perspective projection (paper Eq. 11) with pose per image
// pose[b] = (pitch, yaw, roll, s, tx, ty), rotating about a fixed model point c:
// conventions in shaders/project.glsl. With P = R (S - c):
//   X[b,v] = (s P_x + tx,  ty - s P_y,  s P_z)   (pixels, y down; depth)
// Backward to S and to the pose; fixed-order reductions (deterministic).
#include <array>
#include <vector>

#include "tensor.h"
#include "vk/recorder.h"

namespace auface::ops {

inline constexpr int kPoseParams = 6;

using Center = std::array<float, 3>;
// The rotation centre auface uses for a model: the centroid of its landmarks on the mean face.
Center model_center(const std::vector<float>& mean, const std::vector<uint32_t>& landmarks);

// pose f32[B,6], S f32[B,V,3] -> X f32[B,V,3].
void project_forward(vk::Recorder& rec, const Tensor& pose, const Tensor& S, const Center& c, const Tensor& X);
// gX f32[B,V,3] -> gS f32[B,V,3], gpose f32[B,6] (both overwritten); scratch from
// make_project_scratch(B): per image, the 9 entries of sum_v gp s^T and the two translation sums.
Tensor make_project_scratch(vk::Context& ctx, int64_t B);
void project_backward(vk::Recorder& rec, const Tensor& pose, const Tensor& S, const Center& c, const Tensor& gX,
                      const Tensor& gS, const Tensor& gpose, const Tensor& scratch);

namespace ref {
std::array<double, 9> rotation(double pitch, double yaw, double roll);  // row-major
std::vector<double> project_forward(int64_t B, int64_t V, const std::vector<double>& pose, const std::vector<double>& S,
                                    const Center& c = {0, 0, 0});
void project_backward(int64_t B, int64_t V, const std::vector<double>& pose, const std::vector<double>& S,
                      const std::vector<double>& gX, std::vector<double>& gS, std::vector<double>& gpose,
                      const Center& c = {0, 0, 0});
}  // namespace ref

}  // namespace auface::ops
