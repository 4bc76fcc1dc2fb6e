// Rigid transform + weak perspective (Eq. 11): conventions, finite differences, GPU vs
// reference, determinism.
#include <cmath>
#include <cstring>

#include "op_check.h"
#include "ops/project.h"
#include "vk_test.h"

namespace auface::test {
namespace {

// The module's tests (--gtest_filter=ProjectTest.*): VkTest fails any validation message.
class ProjectTest : public VkTest {};

std::vector<double> random_vec(size_t n, uint32_t seed, double scale) { return randn_f32(n, seed, scale); }

std::vector<double> random_pose(int64_t B, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ang(-0.6, 0.6), sc(5, 15), tr(50, 150);
  std::vector<double> p;
  for (int64_t b = 0; b < B; ++b)
    for (double x : {ang(rng), ang(rng), ang(rng), sc(rng), tr(rng), tr(rng)}) p.push_back(float(x));
  return p;
}

TEST(ProjectRef, ConventionsArePinned) {
  // Identity pose: u = x, v = -y (image y down), depth = z.
  const std::vector<double> S = {1.0, 2.0, 3.0};
  auto X = ops::ref::project_forward(1, 1, {0, 0, 0, 1, 0, 0}, S);
  EXPECT_DOUBLE_EQ(X[0], 1.0);
  EXPECT_DOUBLE_EQ(X[1], -2.0);
  EXPECT_DOUBLE_EQ(X[2], 3.0);
  const std::vector<double> nose = {0.0, 0.0, 10.0};
  // Positive yaw: the nose moves to the image right (the subject turns to their left).
  EXPECT_GT(ops::ref::project_forward(1, 1, {0, 0.3, 0, 1, 0, 0}, nose)[0], 1.0);
  // Positive pitch: the nose moves down in the image (a nod).
  EXPECT_GT(ops::ref::project_forward(1, 1, {0.3, 0, 0, 1, 0, 0}, nose)[1], 1.0);
  // Positive roll: a point on the subject's left (+x) moves up in the image.
  EXPECT_LT(ops::ref::project_forward(1, 1, {0, 0, 0.3, 1, 0, 0}, {5.0, 0.0, 0.0})[1], -1.0);
  // The head turns about the centre c: c itself lands on (tx, ty) whatever the rotation.
  const auto at_c = ops::ref::project_forward(1, 1, {0.3, -0.5, 0.2, 7, 100, 90}, {1.0, 2.0, 9.0}, {1.0f, 2.0f, 9.0f});
  EXPECT_NEAR(at_c[0], 100.0, 1e-12);
  EXPECT_NEAR(at_c[1], 90.0, 1e-12);
  // R is a rotation.
  const auto R = ops::ref::rotation(0.4, -0.7, 0.2);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double d = 0;
      for (int k = 0; k < 3; ++k) d += R[3 * i + k] * R[3 * j + k];
      EXPECT_NEAR(d, i == j ? 1.0 : 0.0, 1e-12);
    }
}

TEST(ProjectRef, BackwardMatchesCentralDifferences) {
  const int64_t B = 2, V = 17;
  auto pose = random_pose(B, 3);
  auto S = random_vec(B * V * 3, 4, 5.0);
  const auto w = random_vec(B * V * 3, 5, 1.0);
  const ops::Center c = {0.5f, -1.0f, 8.0f};
  std::vector<double> gS, gpose;
  ops::ref::project_backward(B, V, pose, S, w, gS, gpose, c);
  auto loss = [&](const std::vector<double>& p, const std::vector<double>& s) {
    return dot(w, ops::ref::project_forward(B, V, p, s, c));
  };
  expect_gradient("pose", pose, gpose, [&](const std::vector<double>& p) { return loss(p, S); });
  expect_gradient("S", S, gS, [&](const std::vector<double>& s) { return loss(pose, s); }, {1e-6, 1e-6, 5});
}

// Cameras for B images: image 0 weak perspective, the others pinholes of focal 300-1300 px
// (faces at 30-130 scale units from the camera, for s in 5-15) with varied principal points.
std::vector<double> random_cameras(int64_t B, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> f(300, 1300), pp(60, 160);
  std::vector<double> cam;
  for (int64_t b = 0; b < B; ++b)
    for (double x : {b == 0 ? 0.0 : 1.0 / f(rng), pp(rng), pp(rng)}) cam.push_back(float(x));
  return cam;
}

TEST(ProjectRef, PinholeConventionsArePinned) {
  const ops::Center c = {1.0f, 2.0f, 9.0f};
  const std::vector<double> pose = {0.3, -0.5, 0.2, 7, 100, 90};
  const std::vector<double> cam = {1.0 / 500, 112, 112};
  // The centre still lands on (tx, ty), at depth 0.
  const auto at_c = ops::ref::project_forward(1, 1, pose, {1.0, 2.0, 9.0}, c, cam);
  EXPECT_NEAR(at_c[0], 100.0, 1e-12);
  EXPECT_NEAR(at_c[1], 90.0, 1e-12);
  EXPECT_NEAR(at_c[2], 0.0, 1e-12);
  // A point nearer the camera than c is magnified about the principal point, one farther away
  // shrunk; depth keeps its order; a very long focal length is the weak perspective.
  const std::vector<double> frontal = {0, 0, 0, 10, 150, 112}, pts = {3.0, 0.0, 5.0, 3.0, 0.0, -5.0};
  const auto weak = ops::ref::project_forward(1, 2, frontal, pts);
  const auto pin = ops::ref::project_forward(1, 2, frontal, pts, {0, 0, 0}, {1.0 / 500, 112, 112});
  EXPECT_GT(pin[0] - 112, weak[0] - 112);  // near: farther from the principal point
  EXPECT_LT(pin[3] - 112, weak[3] - 112);  // far: nearer it
  EXPECT_GT(pin[2], 0.0);
  EXPECT_LT(pin[5], 0.0);
  // u = px + rho (wu - px) with rho = 1 / (1 - kappa s z): the near point at z = 5, s = 10.
  EXPECT_NEAR(pin[0], 112 + (180.0 - 112) / (1 - 50.0 / 500), 1e-9);
  const auto tele = ops::ref::project_forward(1, 2, frontal, pts, {0, 0, 0}, {1e-9, 112, 112});
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(tele[size_t(i)], weak[size_t(i)], 1e-5);
  // Depth is affine in the inverse distance from the camera (so it interpolates linearly on screen).
  const double f = 500, dist0 = f / 10;  // c's distance in model units
  for (int i = 0; i < 2; ++i) {
    const double dist = dist0 - pts[size_t(3 * i + 2)];
    EXPECT_NEAR(pin[size_t(3 * i + 2)], f * f / 10 / dist - f, 1e-9);
  }
}

TEST(ProjectRef, PinholeBackwardMatchesCentralDifferences) {
  const int64_t B = 3, V = 13;
  auto pose = random_pose(B, 13);
  auto S = random_vec(B * V * 3, 14, 5.0);
  auto cam = random_cameras(B, 15);
  const auto w = random_vec(B * V * 3, 16, 1.0);
  const ops::Center c = {0.5f, -1.0f, 8.0f};
  std::vector<double> gS, gpose, gcam;
  ops::ref::project_backward(B, V, pose, S, w, gS, gpose, c, cam, &gcam);
  auto loss = [&](const std::vector<double>& p, const std::vector<double>& s, const std::vector<double>& k) {
    return dot(w, ops::ref::project_forward(B, V, p, s, c, k));
  };
  expect_gradient("pose", pose, gpose, [&](const std::vector<double>& p) { return loss(p, S, cam); });
  expect_gradient("S", S, gS, [&](const std::vector<double>& s) { return loss(pose, s, cam); }, {1e-6, 1e-6, 5});
  // kappa is ~1e-3: its differences need a step of its own size.
  expect_gradient("camera", cam, gcam, [&](const std::vector<double>& k) { return loss(pose, S, k); }, {1e-8, 1e-4, 1});
}

// The weak frame undoes the pinhole's division: weak_frame(project(pinhole)) = project(weak).
TEST(ProjectRef, WeakFrameInvertsThePerspectiveAndDifferentiates) {
  const int64_t B = 3, V = 29;
  const auto pose = random_pose(B, 31);
  const auto S = random_vec(B * V * 3, 32, 5.0);
  const auto cam = random_cameras(B, 33);
  const ops::Center c = {0.5f, -1.0f, 8.0f};
  const auto X = ops::ref::project_forward(B, V, pose, S, c, cam);
  const auto Xw = ops::ref::weak_frame_forward(B, V, cam, X);
  const auto weak = ops::ref::project_forward(B, V, pose, S, c);
  for (size_t i = 0; i < X.size(); ++i) ASSERT_NEAR(Xw[i], weak[i], 1e-9) << i;
  const auto w = random_vec(B * V * 3, 34, 1.0);
  const auto gX = ops::ref::weak_frame_backward(B, V, cam, X, w);
  expect_gradient("X", X, gX,
                  [&](const std::vector<double>& x) { return dot(w, ops::ref::weak_frame_forward(B, V, cam, x)); },
                  {1e-6, 1e-6, 3});
}

TEST_F(ProjectTest, WeakFrameMatchesReferenceAndIsDeterministic) {
  const int64_t B = 3, V = 700;
  const auto cam = random_cameras(B, 41);
  const auto X = ops::ref::project_forward(B, V, random_pose(B, 42), random_vec(B * V * 3, 43, 5.0), {0, 0, 0}, cam);
  const auto g = random_vec(B * V * 3, 44, 1.0);
  auto f32 = [](const std::vector<double>& v) { return std::vector<float>(v.begin(), v.end()); };
  Tensor tc = Tensor::from<float>(ctx(), f32(cam), {B, ops::kCameraParams}, "camera");
  Tensor tX = Tensor::from<float>(ctx(), f32(X), {B, V, 3}, "X");
  Tensor tXw = Tensor::empty(ctx(), {B, V, 3}, DType::f32, "Xw");
  Tensor tg = Tensor::empty(ctx(), {B, V, 3}, DType::f32, "g");
  Tensor tg0 = Tensor::from<float>(ctx(), f32(g), {B, V, 3}, "g0");
  vk::Recorder rec(ctx());
  rec.begin();
  ops::weak_frame_forward(rec, tc, tX, tXw);
  rec.copy(tg0, tg);
  ops::weak_frame_backward(rec, tc, tX, tg);
  rec.end();
  rec.run();
  // The reference on the float inputs the GPU saw.
  const auto Xf = tX.download<float>(), cf = tc.download<float>(), gf = tg0.download<float>();
  const std::vector<double> Xd(Xf.begin(), Xf.end()), cd(cf.begin(), cf.end()), gd(gf.begin(), gf.end());
  expect_close(tXw.download<float>(), ops::ref::weak_frame_forward(B, V, cd, Xd), 1e-6, "Xw");
  expect_close(tg.download<float>(), ops::ref::weak_frame_backward(B, V, cd, Xd, gd), 1e-6, "gX");
  // Image 0 has a weak camera: the frame is the identity there, bit for bit.
  const auto xw = tXw.download<float>(), gx = tg.download<float>();
  for (int64_t i = 0; i < V * 3; ++i) {
    ASSERT_EQ(xw[size_t(i)], Xf[size_t(i)]);
    ASSERT_EQ(gx[size_t(i)], gf[size_t(i)]);
  }
  expect_rerun_identical(rec, {&tXw, &tg});
}

// V = 5000: two chunks of project_bwd_reduce.comp, the second shorter.
void check_project_on_gpu(vk::Context& ctx, const std::vector<double>& cam, uint32_t seed, int64_t V) {
  const int64_t B = 3;
  const auto pose = random_pose(B, seed);
  const auto S = random_vec(B * V * 3, seed + 1, 5.0);
  const auto gX = random_vec(B * V * 3, seed + 2, 1.0);
  auto f32 = [](const std::vector<double>& v) { return std::vector<float>(v.begin(), v.end()); };
  Tensor tp = Tensor::from<float>(ctx, f32(pose), {B, 6}, "pose");
  Tensor tc = Tensor::from<float>(ctx, f32(cam), {B, ops::kCameraParams}, "camera");
  Tensor tS = Tensor::from<float>(ctx, f32(S), {B, V, 3}, "S");
  Tensor tX = Tensor::empty(ctx, {B, V, 3}, DType::f32, "X");
  Tensor tgX = Tensor::from<float>(ctx, f32(gX), {B, V, 3}, "gX");
  Tensor tgS = Tensor::empty(ctx, {B, V, 3}, DType::f32, "gS");
  Tensor tgp = Tensor::empty(ctx, {B, 6}, DType::f32, "gpose");
  Tensor scratch = ops::make_project_scratch(ctx, B, V);
  const ops::Center c = {0.25f, 1.5f, 9.0f};
  vk::Recorder rec(ctx);
  rec.begin();
  ops::project_forward(rec, tp, tc, tS, c, tX);
  ops::project_backward(rec, tp, tc, tS, c, tgX, tgS, tgp, scratch);
  rec.end();
  rec.run();
  const auto X = ops::ref::project_forward(B, V, pose, S, c, cam);
  std::vector<double> gS, gpose;
  ops::ref::project_backward(B, V, pose, S, gX, gS, gpose, c, cam);
  expect_close(tX.download<float>(), X, 1e-6, "X");
  expect_close(tgS.download<float>(), gS, 1e-6, "gS");
  expect_close(tgp.download<float>(), gpose, 2e-5, "gpose");
  expect_rerun_identical(rec, {&tX, &tgS, &tgp});
}

TEST_F(ProjectTest, ProjectMatchesReferenceAndIsDeterministic) {
  for (int64_t V : {1000, 5000}) check_project_on_gpu(ctx(), std::vector<double>(3 * 3, 0.0), 7, V);
}

TEST_F(ProjectTest, PinholeProjectMatchesReferenceAndIsDeterministic) {
  for (int64_t V : {1000, 5000}) check_project_on_gpu(ctx(), random_cameras(3, 21), 17, V);
}

}  // namespace
}  // namespace auface::test
