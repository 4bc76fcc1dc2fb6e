#include "ops/project.h"

#include <algorithm>
#include <cmath>

#include "kernel_limits.h"
#include "ops/ref_math.h"
#include "vk/context.h"
#include "vk/kernel.h"

namespace auface::ops {

namespace {
struct ProjectPush {  // shaders/project.glsl
  uint32_t B, V;
  float cx, cy, cz;
};
static_assert(sizeof(ProjectPush) == 20);

int64_t scratch_per_image(int64_t V) { return int64_t(AUFACE_PROJECT_SCRATCH_PER_IMAGE(uint64_t(V))); }

ProjectPush check_shapes(const Tensor& pose, const Tensor& camera, const Tensor& S, const Center& c, const char* op) {
  if (S.rank() != 3) throw InputError(std::string(op) + ": shape " + S.describe() + " must be [B, V, 3]");
  const int64_t B = S.dim(0), V = S.dim(1);
  S.expect({B, V, 3}, DType::f32);
  pose.expect({B, kPoseParams}, DType::f32);
  camera.expect({B, kCameraParams}, DType::f32);
  if (B > 65535) throw InputError(std::string(op) + ": batch size above 65535");
  return ProjectPush{uint32_t(B), uint32_t(V), c[0], c[1], c[2]};
}
}  // namespace

Center model_center(const std::vector<float>& mean, const std::vector<uint32_t>& landmarks) {
  double c[3] = {0, 0, 0};
  for (uint32_t l : landmarks)
    for (int k = 0; k < 3; ++k) c[k] += mean.at(3 * size_t(l) + k);
  const double n = std::max<size_t>(1, landmarks.size());
  return Center{float(c[0] / n), float(c[1] / n), float(c[2] / n)};
}

double focal_px_from_35mm(double focal_35mm, double diagonal_px) {
  if (!(focal_35mm > 0) || !std::isfinite(focal_35mm) || !(diagonal_px > 0))
    throw InputError("camera: the focal length must be a positive number of millimetres (35 mm equivalent)");
  return focal_35mm / kFullFrameDiagonalMm * diagonal_px;
}

void project_forward(vk::Recorder& rec, const Tensor& pose, const Tensor& camera, const Tensor& S, const Center& c,
                     const Tensor& X) {
  const ProjectPush p = check_shapes(pose, camera, S, c, "project");
  X.expect({p.B, p.V, 3}, DType::f32);
  rec.dispatch(rec.context().kernel("project"), {pose, camera, S, X}, p,
               vk::Groups{uint32_t(vk::ceil_div(p.V, 256)), p.B, 1}, "project");
}

void project_backward(vk::Recorder& rec, const Tensor& pose, const Tensor& camera, const Tensor& S, const Center& c,
                      const Tensor& gX, const Tensor& gS, const Tensor& gpose, const Tensor& scratch) {
  const ProjectPush p = check_shapes(pose, camera, S, c, "project_backward");
  gX.expect({p.B, p.V, 3}, DType::f32);
  gS.expect({p.B, p.V, 3}, DType::f32);
  gpose.expect({p.B, kPoseParams}, DType::f32);
  if (scratch.numel() < p.B * scratch_per_image(p.V) || scratch.dtype() != DType::f32)
    throw InputError("project_backward: scratch " + scratch.describe() +
                     " is too small: make it with make_project_scratch(" + std::to_string(p.B) + ", " +
                     std::to_string(p.V) + ")");
  vk::Context& ctx = rec.context();
  rec.dispatch(ctx.kernel("project_bwd_reduce"), {pose, camera, S, gX, gS, scratch}, p,
               vk::Groups{AUFACE_PROJECT_CHUNKS(p.V), p.B, 1}, "project_bwd/reduce");
  rec.dispatch(ctx.kernel("project_bwd_pose"), {pose, scratch, gpose}, p,
               vk::Groups{uint32_t(vk::ceil_div(p.B, 64)), 1, 1}, "project_bwd/pose");
}

namespace {
struct WeakFramePush {
  uint32_t B, V;
};
WeakFramePush check_weak_frame(const Tensor& camera, const Tensor& X, const Tensor& Y, const char* op) {
  if (X.rank() != 3) throw InputError(std::string(op) + ": points " + X.describe() + " must be [B, V, 3]");
  const int64_t B = X.dim(0), V = X.dim(1);
  X.expect({B, V, 3}, DType::f32);
  Y.expect({B, V, 3}, DType::f32);
  camera.expect({B, kCameraParams}, DType::f32);
  if (B > 65535) throw InputError(std::string(op) + ": batch size above 65535");
  return {uint32_t(B), uint32_t(V)};
}
}  // namespace

void weak_frame_forward(vk::Recorder& rec, const Tensor& camera, const Tensor& X, const Tensor& Xw) {
  const WeakFramePush p = check_weak_frame(camera, X, Xw, "weak_frame");
  rec.dispatch(rec.context().kernel("project_weak_frame"), {camera, X, Xw}, p,
               vk::Groups{uint32_t(vk::ceil_div(p.V, 256)), p.B, 1}, "weak_frame");
}

void weak_frame_backward(vk::Recorder& rec, const Tensor& camera, const Tensor& X, const Tensor& g) {
  const WeakFramePush p = check_weak_frame(camera, X, g, "weak_frame_backward");
  rec.dispatch(rec.context().kernel("project_weak_frame_bwd"), {camera, X, g}, p,
               vk::Groups{uint32_t(vk::ceil_div(p.V, 256)), p.B, 1}, "weak_frame_bwd");
}

Tensor make_project_scratch(vk::Context& ctx, int64_t B, int64_t V) {
  return Tensor::empty(ctx, {B, scratch_per_image(V)}, DType::f32, "project scratch");
}

namespace ref {

namespace {
dmat3 rx(double a) { return from_rows(1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a)); }
dmat3 ry(double a) { return from_rows(std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a)); }
dmat3 rz(double a) { return from_rows(std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1); }
dmat3 drx(double a) { return from_rows(0, 0, 0, 0, -std::sin(a), -std::cos(a), 0, std::cos(a), -std::sin(a)); }
dmat3 dry(double a) { return from_rows(-std::sin(a), 0, std::cos(a), 0, 0, 0, -std::cos(a), 0, -std::sin(a)); }
dmat3 drz(double a) { return from_rows(-std::sin(a), -std::cos(a), 0, std::cos(a), -std::sin(a), 0, 0, 0, 0); }
dmat3 rotation_matrix(double pitch, double yaw, double roll) { return rz(roll) * rx(pitch) * ry(yaw); }

constexpr double kMinDepthRatio = 0.1;  // shaders/project.glsl

struct Camera {
  double kappa = 0, px = 0, py = 0;
};
Camera camera_of(const std::vector<double>& camera, int64_t B, int64_t b) {
  if (camera.empty()) return {};
  if (int64_t(camera.size()) != B * kCameraParams) throw InputError("project reference: camera must be [B, 3]");
  return {camera[3 * b], camera[3 * b + 1], camera[3 * b + 2]};
}
}  // namespace

std::array<double, 9> rotation(double pitch, double yaw, double roll) {
  const dmat3 R = rotation_matrix(pitch, yaw, roll);
  std::array<double, 9> out{};  // row-major
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out[3 * r + c] = R[c][r];
  return out;
}

std::vector<double> project_forward(int64_t B, int64_t V, const std::vector<double>& pose, const std::vector<double>& S,
                                    const Center& c, const std::vector<double>& camera) {
  std::vector<double> X(static_cast<size_t>(B * V * 3));
  const dvec3 center(c[0], c[1], c[2]);
  for (int64_t b = 0; b < B; ++b) {
    const double* q = &pose[6 * b];
    const Camera k = camera_of(camera, B, b);
    const dmat3 R = rotation_matrix(q[0], q[1], q[2]);
    for (int64_t v = 0; v < V; ++v) {
      const dvec3 r = R * (load3(S, size_t(b * V + v)) - center);
      const double m = q[3] * r.z, rho = 1.0 / std::max(1.0 - k.kappa * m, kMinDepthRatio);
      const double wu = q[3] * r.x + q[4], wv = q[5] - q[3] * r.y;
      double* x = &X[(b * V + v) * 3];
      x[0] = k.px + rho * (wu - k.px);
      x[1] = k.py + rho * (wv - k.py);
      x[2] = rho * m;
    }
  }
  return X;
}

void project_backward(int64_t B, int64_t V, const std::vector<double>& pose, const std::vector<double>& S,
                      const std::vector<double>& gX, std::vector<double>& gS, std::vector<double>& gpose,
                      const Center& c, const std::vector<double>& camera, std::vector<double>* gcamera) {
  gS.assign(static_cast<size_t>(B * V * 3), 0.0);
  gpose.assign(static_cast<size_t>(B * 6), 0.0);
  if (gcamera) gcamera->assign(static_cast<size_t>(B * kCameraParams), 0.0);
  const dvec3 center(c[0], c[1], c[2]);
  for (int64_t b = 0; b < B; ++b) {
    const double* q = &pose[6 * b];
    const Camera k = camera_of(camera, B, b);
    const dmat3 R = rotation_matrix(q[0], q[1], q[2]);
    dmat3 M(0.0);  // sum_v gp s^T: the gradient of sum_v gp . (R s) with respect to R
    double su = 0, sv = 0;
    for (int64_t v = 0; v < V; ++v) {
      const size_t i = size_t(b * V + v);
      const dvec3 s = load3(S, i) - center, r = R * s, gx = load3(gX, i);
      // Through the perspective factor to the weak-perspective quantities (wu, wv, m).
      const double m = q[3] * r.z, d = 1.0 - k.kappa * m, rho = 1.0 / std::max(d, kMinDepthRatio);
      const double a = q[3] * r.x + q[4] - k.px, bb = q[5] - q[3] * r.y - k.py;
      const bool clamped = !(d > kMinDepthRatio);
      const double gm = clamped ? rho * gx.z : rho * rho * (k.kappa * (gx.x * a + gx.y * bb) + gx.z);
      const dvec3 g(rho * gx.x, rho * gx.y, gm), gp(g.x, -g.y, g.z);
      if (gcamera) {
        double* gc = &(*gcamera)[size_t(3 * b)];
        if (!clamped) gc[0] += rho * rho * m * (gx.x * a + gx.y * bb + gx.z * m);
        gc[1] += (1.0 - rho) * gx.x;
        gc[2] += (1.0 - rho) * gx.y;
      }
      add3(gS, i, q[3] * (glm::transpose(R) * gp));
      M += glm::outerProduct(gp, s);
      su += g.x;
      sv += g.y;
    }
    gpose[6 * b + 0] = q[3] * frobenius(M, rz(q[2]) * drx(q[0]) * ry(q[1]));
    gpose[6 * b + 1] = q[3] * frobenius(M, rz(q[2]) * rx(q[0]) * dry(q[1]));
    gpose[6 * b + 2] = q[3] * frobenius(M, drz(q[2]) * rx(q[0]) * ry(q[1]));
    gpose[6 * b + 3] = frobenius(M, R);
    gpose[6 * b + 4] = su;
    gpose[6 * b + 5] = sv;
  }
}

std::vector<double> weak_frame_forward(int64_t B, int64_t V, const std::vector<double>& camera,
                                       const std::vector<double>& X) {
  std::vector<double> Xw(X.size());
  for (int64_t b = 0; b < B; ++b) {
    const Camera k = camera_of(camera, B, b);
    for (int64_t v = 0; v < V; ++v) {
      const double* x = &X[size_t((b * V + v) * 3)];
      double* y = &Xw[size_t((b * V + v) * 3)];
      const double q = 1.0 / std::max(1.0 + k.kappa * x[2], 1e-3);
      y[0] = x[0] + (q - 1) * (x[0] - k.px);
      y[1] = x[1] + (q - 1) * (x[1] - k.py);
      y[2] = x[2] * q;
    }
  }
  return Xw;
}

std::vector<double> weak_frame_backward(int64_t B, int64_t V, const std::vector<double>& camera,
                                        const std::vector<double>& X, const std::vector<double>& gXw) {
  std::vector<double> gX(X.size());
  for (int64_t b = 0; b < B; ++b) {
    const Camera k = camera_of(camera, B, b);
    for (int64_t v = 0; v < V; ++v) {
      const size_t o = size_t((b * V + v) * 3);
      const double d = 1.0 + k.kappa * X[o + 2], q = 1.0 / std::max(d, 1e-3);
      gX[o] = q * gXw[o];
      gX[o + 1] = q * gXw[o + 1];
      gX[o + 2] = d > 1e-3 ? q * q * (gXw[o + 2] - k.kappa * ((X[o] - k.px) * gXw[o] + (X[o + 1] - k.py) * gXw[o + 1]))
                           : q * gXw[o + 2];
    }
  }
  return gX;
}

}  // namespace ref

}  // namespace auface::ops
