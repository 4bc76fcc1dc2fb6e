#pragma once
// Rigid transform + projection with pose per image pose[b] = (pitch, yaw, roll, s, tx, ty),
// rotating about a fixed model point c, and a camera per image camera[b] = (kappa, px, py):
// conventions in shaders/project.glsl. With P = R (S - c), weak perspective (paper Eq. 11;
// kappa = 0, the default everywhere):
//   X[b,v] = (s P_x + tx,  ty - s P_y,  s P_z)   (pixels, y down; depth)
// and a pinhole camera of focal length 1 / kappa pixels and principal point (px, py), with
// rho = 1 / (1 - kappa s P_z):
//   X[b,v] = (px + rho (s P_x + tx - px),  py + rho (ty - s P_y - py),  rho s P_z)
// Backward to S and to the pose; fixed-order reductions (deterministic). The camera is an
// input (fixed during a fit's GPU stages); its gradient is in the reference only.
#include <array>
#include <vector>

#include "tensor.h"
#include "vk/recorder.h"

namespace auface::ops {

inline constexpr int kPoseParams = 6;
inline constexpr int kCameraParams = 3;  // kappa = 1 / focal length (pixels), principal point px, py

using Center = std::array<float, 3>;
// The rotation centre auface uses for a model: the centroid of its landmarks on the mean face.
Center model_center(const std::vector<float>& mean, const std::vector<uint32_t>& landmarks);

// A 35 mm-equivalent focal length (mm, measured on the diagonal as the 35 mm format's
// 43.27 mm) in pixels of an image whose diagonal is diagonal_px, and back. InputError for a
// focal length that is not positive.
inline constexpr double kFullFrameDiagonalMm = 43.2666;  // the 36 x 24 mm frame
double focal_px_from_35mm(double focal_35mm, double diagonal_px);
inline double focal_35mm_from_px(double focal_px, double diagonal_px) {
  return focal_px * kFullFrameDiagonalMm / diagonal_px;
}

// pose f32[B,6], camera f32[B,3], S f32[B,V,3] -> X f32[B,V,3].
void project_forward(vk::Recorder& rec, const Tensor& pose, const Tensor& camera, const Tensor& S, const Center& c,
                     const Tensor& X);
// gX f32[B,V,3] -> gS f32[B,V,3], gpose f32[B,6] (both overwritten); scratch from
// make_project_scratch(B, V) (or one made for more vertices): per image, the partial sums of
// the 9 entries of sum_v gp s^T and of the two translation sums (shaders/project_bwd_reduce.comp).
Tensor make_project_scratch(vk::Context& ctx, int64_t B, int64_t V);
void project_backward(vk::Recorder& rec, const Tensor& pose, const Tensor& camera, const Tensor& S, const Center& c,
                      const Tensor& gX, const Tensor& gS, const Tensor& gpose, const Tensor& scratch);

// The weak-perspective frame of projected points: Xw = s D R (S - c) + t, what project gives
// with the camera's kappa set to 0, recovered from X and the camera alone (closed form,
// shaders/project_weak_frame.comp). The renderer computes normals there: in X a pinhole's division
// shears them (measured on the ICT mean face at f = 450 px: median 1.9 deg, 95th percentile
// 6.9 deg). camera f32[B,3], X f32[B,V,3] -> Xw f32[B,V,3].
void weak_frame_forward(vk::Recorder& rec, const Tensor& camera, const Tensor& X, const Tensor& Xw);
// g f32[B,V,3]: dL/dXw in, dL/dX out (in place).
void weak_frame_backward(vk::Recorder& rec, const Tensor& camera, const Tensor& X, const Tensor& g);

namespace ref {
std::vector<double> weak_frame_forward(int64_t B, int64_t V, const std::vector<double>& camera,
                                       const std::vector<double>& X);
std::vector<double> weak_frame_backward(int64_t B, int64_t V, const std::vector<double>& camera,
                                        const std::vector<double>& X, const std::vector<double>& gXw);
std::array<double, 9> rotation(double pitch, double yaw, double roll);  // row-major
// camera: [B,3] or empty (weak perspective for every image).
std::vector<double> project_forward(int64_t B, int64_t V, const std::vector<double>& pose, const std::vector<double>& S,
                                    const Center& c = {0, 0, 0}, const std::vector<double>& camera = {});
// gcamera (optional): dL/dcamera [B,3].
void project_backward(int64_t B, int64_t V, const std::vector<double>& pose, const std::vector<double>& S,
                      const std::vector<double>& gX, std::vector<double>& gS, std::vector<double>& gpose,
                      const Center& c = {0, 0, 0}, const std::vector<double>& camera = {},
                      std::vector<double>* gcamera = nullptr);
}  // namespace ref

}  // namespace auface::ops
