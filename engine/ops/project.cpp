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

constexpr int64_t kScratchPerImage = AUFACE_PROJECT_SCRATCH_PER_IMAGE;

ProjectPush check_shapes(const Tensor& pose, const Tensor& S, const Center& c, const char* op) {
  if (S.rank() != 3) throw InputError(std::string(op) + ": shape " + S.describe() + " must be [B, V, 3]");
  const int64_t B = S.dim(0), V = S.dim(1);
  S.expect({B, V, 3}, DType::f32);
  pose.expect({B, kPoseParams}, DType::f32);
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

void project_forward(vk::Recorder& rec, const Tensor& pose, const Tensor& S, const Center& c, const Tensor& X) {
  const ProjectPush p = check_shapes(pose, S, c, "project");
  X.expect({p.B, p.V, 3}, DType::f32);
  rec.dispatch(rec.context().kernel("project"), {pose, S, X}, p, vk::Groups{uint32_t(vk::ceil_div(p.V, 256)), p.B, 1},
               "project");
}

void project_backward(vk::Recorder& rec, const Tensor& pose, const Tensor& S, const Center& c, const Tensor& gX,
                      const Tensor& gS, const Tensor& gpose, const Tensor& scratch) {
  const ProjectPush p = check_shapes(pose, S, c, "project_backward");
  gX.expect({p.B, p.V, 3}, DType::f32);
  gS.expect({p.B, p.V, 3}, DType::f32);
  gpose.expect({p.B, kPoseParams}, DType::f32);
  scratch.expect({p.B, kScratchPerImage}, DType::f32);
  vk::Context& ctx = rec.context();
  rec.dispatch(ctx.kernel("project_bwd_shape"), {pose, gX, gS}, p, vk::Groups{uint32_t(vk::ceil_div(p.V, 256)), p.B, 1},
               "project_bwd/shape");
  rec.dispatch(ctx.kernel("project_bwd_reduce"), {S, gX, scratch}, p, vk::Groups{11, p.B, 1}, "project_bwd/reduce");
  rec.dispatch(ctx.kernel("project_bwd_pose"), {pose, scratch, gpose}, p,
               vk::Groups{uint32_t(vk::ceil_div(p.B, 64)), 1, 1}, "project_bwd/pose");
}

Tensor make_project_scratch(vk::Context& ctx, int64_t B) {
  return Tensor::empty(ctx, {B, kScratchPerImage}, DType::f32, "project scratch");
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
}  // namespace

std::array<double, 9> rotation(double pitch, double yaw, double roll) {
  const dmat3 R = rotation_matrix(pitch, yaw, roll);
  std::array<double, 9> out{};  // row-major
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out[3 * r + c] = R[c][r];
  return out;
}

std::vector<double> project_forward(int64_t B, int64_t V, const std::vector<double>& pose, const std::vector<double>& S,
                                    const Center& c) {
  std::vector<double> X(static_cast<size_t>(B * V * 3));
  const dvec3 center(c[0], c[1], c[2]);
  for (int64_t b = 0; b < B; ++b) {
    const double* q = &pose[6 * b];
    const dmat3 R = rotation_matrix(q[0], q[1], q[2]);
    for (int64_t v = 0; v < V; ++v) {
      const dvec3 r = R * (load3(S, size_t(b * V + v)) - center);
      double* x = &X[(b * V + v) * 3];
      x[0] = q[3] * r.x + q[4];
      x[1] = q[5] - q[3] * r.y;
      x[2] = q[3] * r.z;
    }
  }
  return X;
}

void project_backward(int64_t B, int64_t V, const std::vector<double>& pose, const std::vector<double>& S,
                      const std::vector<double>& gX, std::vector<double>& gS, std::vector<double>& gpose,
                      const Center& c) {
  gS.assign(static_cast<size_t>(B * V * 3), 0.0);
  gpose.assign(static_cast<size_t>(B * 6), 0.0);
  const dvec3 center(c[0], c[1], c[2]);
  for (int64_t b = 0; b < B; ++b) {
    const double* q = &pose[6 * b];
    const dmat3 R = rotation_matrix(q[0], q[1], q[2]);
    dmat3 M(0.0);  // sum_v gp s^T: the gradient of sum_v gp . (R s) with respect to R
    double su = 0, sv = 0;
    for (int64_t v = 0; v < V; ++v) {
      const size_t i = size_t(b * V + v);
      const dvec3 g = load3(gX, i), gp(g.x, -g.y, g.z), s = load3(S, i) - center;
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

}  // namespace ref

}  // namespace auface::ops
